// Worst-case stack by painting: fill the free RAM below the stack with a
// pattern, run the code, then find the lowest word that changed.
#pragma once

#include <cstdint>

extern "C" std::uint32_t __stack_limit[];

namespace dsarl_target {

inline constexpr std::uint32_t kStackPaint = 0x5AC3A55Cu;

inline std::uintptr_t stack_pointer() {
  std::uintptr_t sp;
  asm volatile("mov %0, sp" : "=r"(sp));
  return sp;
}

// Paints from the end of .bss up to a little below the caller's frame.
__attribute__((noinline)) inline void paint_stack() {
  volatile std::uint32_t* p = __stack_limit;
  volatile std::uint32_t* end = reinterpret_cast<volatile std::uint32_t*>(stack_pointer() - 256);
  while (p < end) *p++ = kStackPaint;
}

// Bytes used below `reference_sp` (the stack pointer where the measured code
// was called) since paint_stack().
inline std::uint32_t stack_used_below(std::uintptr_t reference_sp) {
  const std::uint32_t* p = __stack_limit;
  while (reinterpret_cast<std::uintptr_t>(p) < reference_sp && *p == kStackPaint) ++p;
  return static_cast<std::uint32_t>(reference_sp - reinterpret_cast<std::uintptr_t>(p));
}

}  // namespace dsarl_target
