// Output and exit through ARM semihosting (QEMU:
// -semihosting-config enable=on,target=native). Our own two calls instead of
// newlib's stdio, which would pull in malloc for its buffers.
#pragma once

#include <cstdint>

namespace dsarl_target {

// A NUL-terminated string to the host's stdout.
void write(const char* text);

// Ends the QEMU run: exit status 0 when ok, 1 otherwise.
[[noreturn]] void exit(bool ok);

}  // namespace dsarl_target
