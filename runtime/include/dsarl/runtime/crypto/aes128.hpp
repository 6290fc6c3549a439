// AES-128 encryption (FIPS-197), the block cipher under the frames' CMAC.
// Only the forward direction: CMAC never decrypts. 32-bit table form, one
// 1 KB table (T0) rotated for the other three columns, so a block costs about
// 16 table loads per round on a Cortex-M and needs no heap. The tables are
// computed at compile time from the field arithmetic, not typed in.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

namespace dsarl::crypto {

namespace aes_detail {

constexpr std::uint8_t xtime(std::uint8_t x) {
  return static_cast<std::uint8_t>((x << 1) ^ ((x & 0x80u) != 0 ? 0x1bu : 0u));
}

constexpr std::uint8_t gf_mul(std::uint8_t a, std::uint8_t b) {
  std::uint8_t p = 0;
  for (int i = 0; i < 8; ++i) {
    if ((b & 1u) != 0) p = static_cast<std::uint8_t>(p ^ a);
    a = xtime(a);
    b = static_cast<std::uint8_t>(b >> 1);
  }
  return p;
}

constexpr std::uint8_t rotl8(std::uint8_t x, int n) { return static_cast<std::uint8_t>((x << n) | (x >> (8 - n))); }

// S(x) = affine(x^-1) in GF(2^8) with x^8 + x^4 + x^3 + x + 1 (FIPS-197 5.1.1).
constexpr std::array<std::uint8_t, 256> make_sbox() {
  std::array<std::uint8_t, 256> s{};
  for (int x = 0; x < 256; ++x) {
    std::uint8_t inv = 0;
    for (int y = 1; y < 256 && x != 0; ++y) {
      if (gf_mul(static_cast<std::uint8_t>(x), static_cast<std::uint8_t>(y)) == 1) {
        inv = static_cast<std::uint8_t>(y);
        break;
      }
    }
    s[static_cast<std::size_t>(x)] =
        static_cast<std::uint8_t>(inv ^ rotl8(inv, 1) ^ rotl8(inv, 2) ^ rotl8(inv, 3) ^ rotl8(inv, 4) ^ 0x63u);
  }
  return s;
}

inline constexpr std::array<std::uint8_t, 256> kSbox = make_sbox();

// T0[x]: column (2, 1, 1, 3) * S(x), row 0 in the low byte.
constexpr std::array<std::uint32_t, 256> make_t0() {
  std::array<std::uint32_t, 256> t{};
  for (std::size_t x = 0; x < 256; ++x) {
    const std::uint32_t s = kSbox[x];
    t[x] = static_cast<std::uint32_t>(gf_mul(kSbox[x], 2)) | (s << 8) | (s << 16) |
           (static_cast<std::uint32_t>(gf_mul(kSbox[x], 3)) << 24);
  }
  return t;
}

inline constexpr std::array<std::uint32_t, 256> kT0 = make_t0();

constexpr std::uint32_t rotl32(std::uint32_t x, int n) { return (x << n) | (x >> (32 - n)); }

inline std::uint32_t load_le32(const std::uint8_t* p) {
  return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
         (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
}

inline void store_le32(std::uint32_t w, std::uint8_t* p) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>(w >> (8 * i));
}

inline std::uint32_t sub_word(std::uint32_t w) {
  std::uint32_t r = 0;
  for (int i = 0; i < 4; ++i) r |= static_cast<std::uint32_t>(kSbox[(w >> (8 * i)) & 0xffu]) << (8 * i);
  return r;
}

inline std::uint8_t byte_of(std::uint32_t w, int row) { return static_cast<std::uint8_t>(w >> (8 * row)); }

}  // namespace aes_detail

inline constexpr std::size_t kAesBlockBytes = 16;

// The expanded key: 11 round keys of 4 column words (row 0 in the low byte).
struct Aes128Key {
  std::uint32_t round_key[44];
};

inline Aes128Key aes128_expand_key(const std::uint8_t key[16]) {
  using namespace aes_detail;
  Aes128Key k{};
  for (int i = 0; i < 4; ++i) k.round_key[i] = load_le32(key + 4 * i);
  std::uint8_t rcon = 1;
  for (int i = 4; i < 44; ++i) {
    std::uint32_t t = k.round_key[i - 1];
    if (i % 4 == 0) {
      t = sub_word(rotl32(t, 24)) ^ rcon;  // RotWord moves byte 1 to row 0: a right rotation here
      rcon = xtime(rcon);
    }
    k.round_key[i] = k.round_key[i - 4] ^ t;
  }
  return k;
}

// out = AES-128(key, in); in and out may be the same buffer.
inline void aes128_encrypt_block(const Aes128Key& key, const std::uint8_t in[16], std::uint8_t out[16]) {
  using namespace aes_detail;
  const std::uint32_t* rk = key.round_key;
  std::uint32_t s[4];
  for (int c = 0; c < 4; ++c) s[c] = load_le32(in + 4 * c) ^ rk[c];
  for (int round = 1; round < 10; ++round) {
    std::uint32_t t[4];
    for (int c = 0; c < 4; ++c) {  // SubBytes, ShiftRows and MixColumns at once
      t[c] = kT0[byte_of(s[c], 0)] ^ rotl32(kT0[byte_of(s[(c + 1) % 4], 1)], 8) ^
             rotl32(kT0[byte_of(s[(c + 2) % 4], 2)], 16) ^ rotl32(kT0[byte_of(s[(c + 3) % 4], 3)], 24) ^
             rk[4 * round + c];
    }
    for (int c = 0; c < 4; ++c) s[c] = t[c];
  }
  for (int c = 0; c < 4; ++c) {  // the last round has no MixColumns
    std::uint32_t w = 0;
    for (int r = 0; r < 4; ++r) w |= static_cast<std::uint32_t>(kSbox[byte_of(s[(c + r) % 4], r)]) << (8 * r);
    store_le32(w ^ rk[40 + c], out + 4 * c);
  }
}

}  // namespace dsarl::crypto
