// numpy's legacy RandomState (np.random.seed / random / uniform / choice),
// bit-identical, so that scenario i here is CrowdNav's scenario i.
#pragma once

#include <cstdint>
#include <random>

namespace dsarl::sim {

class NumpyRandomState {
 public:
  explicit NumpyRandomState(std::uint32_t seed = 0) : gen_(seed) {}

  // np.random.seed(seed): legacy seeding is MT19937's init_genrand, which is
  // exactly std::mt19937(seed).
  void seed(std::uint32_t seed) { gen_.seed(seed); }

  // np.random.random(): 53-bit double from two 32-bit draws.
  double random() {
    const std::uint32_t a = static_cast<std::uint32_t>(gen_()) >> 5;
    const std::uint32_t b = static_cast<std::uint32_t>(gen_()) >> 6;
    return (a * 67108864.0 + b) / 9007199254740992.0;
  }

  // np.random.uniform(low, high).
  double uniform(double low, double high) { return low + (high - low) * random(); }

  // np.random.choice(n) == randint(0, n): masked rejection sampling on 32-bit
  // draws, the legacy path for ranges below 2^32. n must be >= 1.
  std::uint32_t choice(std::uint32_t n) {
    const std::uint32_t max = n - 1;
    if (max == 0) return 0;
    std::uint32_t mask = max;
    mask |= mask >> 1;
    mask |= mask >> 2;
    mask |= mask >> 4;
    mask |= mask >> 8;
    mask |= mask >> 16;
    std::uint32_t v = 0;
    do {
      v = static_cast<std::uint32_t>(gen_()) & mask;
    } while (v > max);
    return v;
  }

 private:
  std::mt19937 gen_;
};

}  // namespace dsarl::sim
