// SIGINT and SIGTERM set a flag the programs' loops check, so they stop at
// the next wait and report what they counted instead of dying mid-frame.
#pragma once

#include <signal.h>

#include <atomic>

namespace dsarl::tools {

inline std::atomic<bool>& stop_requested() {
  static std::atomic<bool> flag{false};  // lock-free: safe to set from a handler
  return flag;
}

extern "C" inline void dsarl_on_stop_signal(int) { stop_requested().store(true); }

inline void stop_on_sigint_and_sigterm() {
  struct sigaction sa {};
  sa.sa_handler = &dsarl_on_stop_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

}  // namespace dsarl::tools
