// AES-128 and AES-128-CMAC against the published vectors: FIPS-197
// Appendix C.1 (and B), RFC 4493 section 4 (NIST SP 800-38B D.1).
#include <gtest/gtest.h>

#include <cstdint>
#include <string>
#include <vector>

#include "dsarl/runtime/crypto/aes128.hpp"
#include "dsarl/runtime/crypto/cmac.hpp"

namespace {

using dsarl::crypto::aes128_cmac;
using dsarl::crypto::aes128_encrypt_block;
using dsarl::crypto::aes128_expand_key;
using dsarl::crypto::Cmac;

std::vector<std::uint8_t> hex(const std::string& s) {
  std::vector<std::uint8_t> out;
  for (std::size_t i = 0; i + 1 < s.size(); i += 2)
    out.push_back(static_cast<std::uint8_t>(std::stoi(s.substr(i, 2), nullptr, 16)));
  return out;
}

std::string to_hex(const std::uint8_t* p, std::size_t n) {
  static const char* d = "0123456789abcdef";
  std::string s;
  for (std::size_t i = 0; i < n; ++i) {
    s += d[p[i] >> 4];
    s += d[p[i] & 15];
  }
  return s;
}

TEST(Aes128, Fips197AppendixC1) {
  const auto key = hex("000102030405060708090a0b0c0d0e0f");
  const auto pt = hex("00112233445566778899aabbccddeeff");
  std::uint8_t ct[16];
  aes128_encrypt_block(aes128_expand_key(key.data()), pt.data(), ct);
  EXPECT_EQ(to_hex(ct, 16), "69c4e0d86a7b0430d8cdb78070b4c55a");
}

TEST(Aes128, Fips197AppendixBAndItsLastRoundKey) {
  const auto key = hex("2b7e151628aed2a6abf7158809cf4f3c");
  const auto k = aes128_expand_key(key.data());
  std::uint8_t last[16];
  for (int c = 0; c < 4; ++c) {
    for (int r = 0; r < 4; ++r) last[4 * c + r] = static_cast<std::uint8_t>(k.round_key[40 + c] >> (8 * r));
  }
  EXPECT_EQ(to_hex(last, 16), "d014f9a8c9ee2589e13f0cc8b6630ca6");  // FIPS-197 A.1, w[40..43]
  const auto pt = hex("3243f6a8885a308d313198a2e0370734");
  std::uint8_t ct[16];
  aes128_encrypt_block(k, pt.data(), ct);
  EXPECT_EQ(to_hex(ct, 16), "3925841d02dc09fbdc118597196a0b32");
}

struct CmacVector {
  std::size_t length;
  const char* tag;
};

class Rfc4493 : public ::testing::TestWithParam<CmacVector> {};

const char* kRfcMessage =
    "6bc1bee22e409f96e93d7e117393172aae2d8a571e03ac9c9eb76fac45af8e51"
    "30c81c46a35ce411e5fbc1191a0a52eff69f2445df4f9b17ad2b417be66c3710";

TEST_P(Rfc4493, TagOfTheExampleMessage) {
  const auto key = aes128_expand_key(hex("2b7e151628aed2a6abf7158809cf4f3c").data());
  const auto msg = hex(kRfcMessage);
  std::uint8_t tag[16];
  aes128_cmac(key, msg.data(), GetParam().length, tag);
  EXPECT_EQ(to_hex(tag, 16), GetParam().tag);
}

TEST_P(Rfc4493, FedInPiecesGivesTheSameTag) {
  const auto key = aes128_expand_key(hex("2b7e151628aed2a6abf7158809cf4f3c").data());
  const auto msg = hex(kRfcMessage);
  for (std::size_t piece : {1u, 3u, 7u, 16u, 17u}) {
    Cmac mac(key);
    for (std::size_t at = 0; at < GetParam().length; at += piece) {
      mac.update(msg.data() + at, std::min(piece, GetParam().length - at));
    }
    std::uint8_t tag[16];
    mac.finish(tag);
    EXPECT_EQ(to_hex(tag, 16), GetParam().tag) << "pieces of " << piece;
  }
}

INSTANTIATE_TEST_SUITE_P(Examples, Rfc4493,
                         ::testing::Values(CmacVector{0, "bb1d6929e95937287fa37d129b756746"},
                                           CmacVector{16, "070a16b46b4d4144f79bdd9dd04a287c"},
                                           CmacVector{40, "dfa66747de9ae63030ca32611497c827"},
                                           CmacVector{64, "51f0bebf7e3b9d92fc49741779363cfe"}));

TEST(Cmac, FinishResetsForTheNextMessage) {
  const auto key = aes128_expand_key(hex("2b7e151628aed2a6abf7158809cf4f3c").data());
  const auto msg = hex(kRfcMessage);
  Cmac mac(key);
  std::uint8_t first[16], second[16];
  mac.update(msg.data(), 40);
  mac.finish(first);
  mac.update(msg.data(), 40);
  mac.finish(second);
  EXPECT_EQ(to_hex(first, 16), to_hex(second, 16));
}

TEST(Cmac, TagsEqualComparesEveryByte) {
  const std::uint8_t a[4] = {1, 2, 3, 4}, b[4] = {1, 2, 3, 5};
  EXPECT_TRUE(dsarl::crypto::tags_equal(a, a, 4));
  EXPECT_FALSE(dsarl::crypto::tags_equal(a, b, 4));
  EXPECT_TRUE(dsarl::crypto::tags_equal(a, b, 3));
}

}  // namespace
