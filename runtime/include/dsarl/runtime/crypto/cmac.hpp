// AES-128-CMAC (RFC 4493 / NIST SP 800-38B): the message authentication code
// of the authenticated frames. Incremental, so a snapshot's records can be
// fed as they arrive; no heap. Tags are truncated by taking their first
// bytes, as SecOC does (its MAC is the most significant bits).
#pragma once

#include <cstddef>
#include <cstdint>

#include "dsarl/runtime/crypto/aes128.hpp"

namespace dsarl::crypto {

class Cmac {
 public:
  // The subkeys K1 and K2 from L = AES(K, 0) (RFC 4493 2.3).
  explicit Cmac(const Aes128Key& key) : key_(&key) {
    std::uint8_t l[kAesBlockBytes] = {};
    aes128_encrypt_block(key, l, l);
    double_block(l, k1_);
    double_block(k1_, k2_);
    reset();
  }

  void reset() {
    for (std::uint8_t& b : x_) b = 0;
    buffered_ = 0;
  }

  void update(const std::uint8_t* data, std::size_t n) {
    for (std::size_t i = 0; i < n; ++i) {
      // A full buffer is encrypted only when more data follows: the last block is special.
      if (buffered_ == kAesBlockBytes) {
        aes128_encrypt_block(*key_, x_, x_);
        buffered_ = 0;
      }
      x_[buffered_++] ^= data[i];
    }
  }

  // The full 16-byte tag; the object is reset for the next message.
  void finish(std::uint8_t tag[kAesBlockBytes]) {
    if (buffered_ == kAesBlockBytes) {
      for (std::size_t i = 0; i < kAesBlockBytes; ++i) x_[i] ^= k1_[i];
    } else {
      x_[buffered_] ^= 0x80;  // padding 10...0
      for (std::size_t i = 0; i < kAesBlockBytes; ++i) x_[i] ^= k2_[i];
    }
    aes128_encrypt_block(*key_, x_, tag);
    reset();
  }

 private:
  // Left shift by one bit of a big-endian 128-bit value, reduced by R = 0x87.
  static void double_block(const std::uint8_t in[kAesBlockBytes], std::uint8_t out[kAesBlockBytes]) {
    const bool msb = (in[0] & 0x80u) != 0;
    for (std::size_t i = 0; i < kAesBlockBytes; ++i) {
      const std::uint8_t next = i + 1 < kAesBlockBytes ? in[i + 1] : 0;
      out[i] = static_cast<std::uint8_t>((in[i] << 1) | (next >> 7));
    }
    if (msb) out[kAesBlockBytes - 1] ^= 0x87u;
  }

  const Aes128Key* key_;
  std::uint8_t k1_[kAesBlockBytes];
  std::uint8_t k2_[kAesBlockBytes];
  std::uint8_t x_[kAesBlockBytes];  // the CBC chain with the pending block XORed in
  std::size_t buffered_ = 0;
};

// One whole message.
inline void aes128_cmac(const Aes128Key& key, const std::uint8_t* data, std::size_t n,
                        std::uint8_t tag[kAesBlockBytes]) {
  Cmac mac(key);
  mac.update(data, n);
  mac.finish(tag);
}

// Compares a received truncated tag with the computed one in time that does
// not depend on where they differ, so a forger learns nothing from timing.
inline bool tags_equal(const std::uint8_t* a, const std::uint8_t* b, std::size_t n) {
  std::uint8_t diff = 0;
  for (std::size_t i = 0; i < n; ++i) diff = static_cast<std::uint8_t>(diff | (a[i] ^ b[i]));
  return diff == 0;
}

}  // namespace dsarl::crypto
