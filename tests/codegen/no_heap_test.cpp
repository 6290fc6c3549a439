// decide() of a generated kernel never allocates: malloc/calloc/realloc
// (wrapped at link time) and every operator new are counted while it runs.
#include <gtest/gtest.h>

#include <cstdlib>
#include <new>

#include "dsarl/codegen/fixed_engine.hpp"
#include "dsarl/model/model.hpp"
#include "dsarl/world/world.hpp"
#include "dsarl_invisible_float.hpp"
#include "dsarl_invisible_q16.hpp"

namespace {
bool g_counting = false;
long g_allocations = 0;
void note() {
  if (g_counting) ++g_allocations;
}
}  // namespace

extern "C" {
void* __real_malloc(std::size_t);
void* __real_calloc(std::size_t, std::size_t);
void* __real_realloc(void*, std::size_t);
void* __wrap_malloc(std::size_t n) {
  note();
  return __real_malloc(n);
}
void* __wrap_calloc(std::size_t a, std::size_t b) {
  note();
  return __real_calloc(a, b);
}
void* __wrap_realloc(void* p, std::size_t n) {
  note();
  return __real_realloc(p, n);
}
}

void* operator new(std::size_t n) {
  note();
  if (void* p = __real_malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) {
  note();
  if (void* p = __real_malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

TEST(NoHeap, TheCounterSeesAllocations) {
  g_allocations = 0;
  g_counting = true;
  // volatile: the compiler may not elide these allocations.
  int* volatile p = new int(3);
  void* volatile m = std::malloc(16);
  g_counting = false;
  delete p;
  std::free(m);
  EXPECT_EQ(g_allocations, 2);
}

// Both kinds of generated kernel: fixed point and float32.
void expect_no_allocation(void (*decide)(const dsarl::q::Observation&, dsarl::q::Decision&)) {
  const dsarl::model::Model model = dsarl::model::load_model(DSARL_WEIGHTS_DIR "/dsarl_invisible.json");
  dsarl::sim::CrowdWorld world(model.env);
  world.reset(dsarl::sim::Phase::kTest, 3);
  dsarl::q::Observation obs{};
  ASSERT_TRUE(dsarl::codegen::to_observation(world.robot(), world.observation(), obs, nullptr));
  dsarl::q::Decision d{};
  g_allocations = 0;
  g_counting = true;
  for (int human_count : {5, 0, 1, 14}) {
    dsarl::q::Observation o = obs;
    if (human_count == 14) {
      for (int i = 5; i < 14; ++i) o.humans[i] = o.humans[i % 5];
    }
    o.human_count = human_count;
    decide(o, d);
  }
  g_counting = false;
  EXPECT_EQ(g_allocations, 0);
  EXPECT_EQ(d.status, dsarl::q::DecisionStatus::kOk);
}

TEST(NoHeap, DecideAllocatesNothing) { expect_no_allocation(dsarl_generated::dsarl_invisible_q16::decide); }

TEST(NoHeap, FloatDecideAllocatesNothing) { expect_no_allocation(dsarl_generated::dsarl_invisible_float::decide); }
