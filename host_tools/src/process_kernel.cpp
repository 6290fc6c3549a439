#include "process_kernel.hpp"

#include "dsarl/codegen/compare.hpp"
#include "dsarl/model/model.hpp"

#ifdef DSARL_GENERATED_KERNEL_HEADER
#include DSARL_GENERATED_KERNEL_HEADER
#endif

namespace dsarl::tools {

namespace {
void decide_with_engine(void* context, const q::Observation& o, q::Decision& d) {
  static_cast<codegen::DecisionEngine*>(context)->decide(o, d);
}
#ifdef DSARL_GENERATED_KERNEL_NAMESPACE
void decide_generated(void*, const q::Observation& o, q::Decision& d) { DSARL_GENERATED_KERNEL_NAMESPACE::decide(o, d); }
constexpr const char* kKernels[] = {"in-memory", "generated"};
#else
constexpr const char* kKernels[] = {"in-memory"};
#endif
}  // namespace

void add_process_kernel_options(CLI::App& app, ProcessKernelOptions& o) {
  app.add_option("--policy", o.policy, "weights file (weights/NAME.json, SARL or DSARL)")->required();
  app.add_option("--kernel", o.kernel, "in-memory: quantize --policy now; generated: the kernel built into this program")
      ->check(CLI::IsMember(std::vector<std::string>(std::begin(kKernels), std::end(kKernels))))
      ->capture_default_str();
  app.add_option("--engine", o.engine, "fixed-point kernel, quantized in memory exactly as `dsarl codegen` does")
      ->check(CLI::IsMember({"q16", "q8w16"}))
      ->capture_default_str();
  app.add_option("--calibration-episodes", o.calibration_episodes, "training episodes to calibrate on (both programs must agree)")
      ->check(CLI::Range(1u, 10000u))
      ->capture_default_str();
  app.add_option("--max-humans", o.max_humans, "humans the kernel values (nearest first)")
      ->check(CLI::Range(1, q::kObservationCapacity))
      ->capture_default_str();
}

fw::DecisionKernel ProcessKernel::kernel() const {
#ifdef DSARL_GENERATED_KERNEL_NAMESPACE
  if (!engine) return {&decide_generated, nullptr};
#endif
  return {&decide_with_engine, engine.get()};
}

ProcessKernel load_process_kernel(const ProcessKernelOptions& o) {
  if (o.kernel == "generated") return {};
  const model::Model m = model::load_model(o.policy);
  codegen::CalibrationOptions calibration;
  calibration.episodes = o.calibration_episodes;
  auto tables = codegen::quantize_in_memory(m, codegen::parse_precision(o.engine), calibration, o.max_humans);
  ProcessKernel k;
  k.engine = codegen::make_engine(tables, codegen::EngineKind::kHoisted);
  return k;
}

}  // namespace dsarl::tools
