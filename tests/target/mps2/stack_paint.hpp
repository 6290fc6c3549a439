// Worst-case stack by painting: fill the free RAM below the stack with a
// pattern, run the code, then find the lowest word that changed.
#pragma once

#include <cstdint>

extern "C" std::uint32_t __stack_limit[], __stack_top[];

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

// Bytes used since paint_stack() by everything from reset on: startup,
// target_main and what it called (and any interrupt taken meanwhile). The
// few hundred bytes above the painted area count as used.
inline std::uint32_t stack_used_since_reset() {
  return stack_used_below(reinterpret_cast<std::uintptr_t>(__stack_top));
}

// The stack one call uses, painted just for it: fills `window_words` below
// the current stack pointer, calls fn(), and returns how far below that
// pointer the lowest changed word is, or window_words * 4 when the window
// was too small. Interrupts are masked meanwhile (PRIMASK; a SysTick wrap
// stays pending and is taken afterwards), so what is measured is the call's
// own stack, the figure a call-graph bound of that call must cover. Inline,
// with no call of its own around the painting: nothing else moves sp.
template <int kWindowWords, typename Fn>
inline std::uint32_t stack_of_call(Fn&& fn) {
  asm volatile("cpsid i" ::: "memory");
  const std::uintptr_t sp = stack_pointer();
  volatile std::uint32_t* const low = reinterpret_cast<volatile std::uint32_t*>(sp) - kWindowWords;
  for (int i = 0; i < kWindowWords; ++i) low[i] = kStackPaint;
  fn();
  int untouched = 0;
  while (untouched < kWindowWords && low[untouched] == kStackPaint) ++untouched;
  asm volatile("cpsie i" ::: "memory");
  return static_cast<std::uint32_t>(kWindowWords - untouched) * 4U;
}

}  // namespace dsarl_target
