#include "semihosting.hpp"

namespace dsarl_target {

namespace {

// The semihosting call: operation in r0, argument in r1, BKPT 0xAB.
std::uint32_t semihost(std::uint32_t op, const void* arg) {
  register std::uint32_t r0 asm("r0") = op;
  register const void* r1 asm("r1") = arg;
  asm volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
  return r0;
}

constexpr std::uint32_t kSysWrite0 = 0x04;
constexpr std::uint32_t kSysExit = 0x18;
constexpr std::uint32_t kApplicationExit = 0x20026;      // QEMU exits with status 0
constexpr std::uint32_t kRunTimeErrorUnknown = 0x20023;  // status 1

}  // namespace

void write(const char* text) { semihost(kSysWrite0, text); }

void exit(bool ok) {
  // On 32-bit ARM, SYS_EXIT takes the reason code itself in r1.
  semihost(kSysExit, reinterpret_cast<const void*>(ok ? kApplicationExit : kRunTimeErrorUnknown));
  for (;;) {
  }
}

}  // namespace dsarl_target
