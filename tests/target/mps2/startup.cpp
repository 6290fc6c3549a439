// Reset and fault handling for the QEMU mps2 boards (Cortex-M4 an386,
// Cortex-M7 an500): copy .data, clear .bss, enable the FPU, run static
// constructors, then target_main(). Any fault ends the QEMU run with a failure
// status (semihosting), so a crashed test fails instead of hanging.
#include <cstdint>

#include "entry.hpp"
#include "semihosting.hpp"
#include "systick.hpp"

extern "C" {
extern std::uint32_t __data_load[], __data_start[], __data_end[], __bss_start[], __bss_end[], __stack_top[];
extern void (*__init_array_start[])();
extern void (*__init_array_end[])();
[[noreturn]] void dsarl_reset_handler();
}

namespace {

[[noreturn]] void fault_handler() {
  dsarl_target::write("fault: the program took an exception\n");
  dsarl_target::exit(false);
}

// Coprocessor Access Control Register: full access to CP10/CP11 (the FPU).
// Hard-float code may spill through FPU registers, so this comes first.
void enable_fpu() {
  volatile std::uint32_t& cpacr = *reinterpret_cast<volatile std::uint32_t*>(0xE000ED88u);
  cpacr = cpacr | (0xFu << 20);
  asm volatile("dsb\n isb" ::: "memory");
}

}  // namespace

extern "C" [[noreturn]] void dsarl_reset_handler() {
  enable_fpu();
  for (std::uint32_t *src = __data_load, *dst = __data_start; dst < __data_end;) *dst++ = *src++;
  for (std::uint32_t* p = __bss_start; p < __bss_end;) *p++ = 0;
  for (auto f = __init_array_start; f < __init_array_end; ++f) (*f)();
  dsarl_target::exit(target_main() == 0);
}

// Initial stack pointer, reset, then NMI .. SysTick (the 14 system
// exceptions, SysTick last); no device interrupt is enabled.
using Vector = void (*)();
extern "C" __attribute__((section(".vectors"), used))
const Vector dsarl_vectors[16] = {reinterpret_cast<Vector>(__stack_top),
                                  dsarl_reset_handler,
                                  fault_handler,
                                  fault_handler,
                                  fault_handler,
                                  fault_handler,
                                  fault_handler,
                                  nullptr,
                                  nullptr,
                                  nullptr,
                                  nullptr,
                                  fault_handler,
                                  fault_handler,
                                  nullptr,
                                  fault_handler,
                                  dsarl_systick_handler};
