#include "process_kernel.hpp"

#include <stdexcept>
#include <string>

#include "built_in_kernel.hpp"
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
void decide_generated(void*, const q::Observation& o, q::Decision& d) {
  DSARL_GENERATED_KERNEL_NAMESPACE::decide(o, d);
}
constexpr const char* kKernels[] = {"in-memory", "generated"};
#else
constexpr const char* kKernels[] = {"in-memory"};
#endif
}  // namespace

void add_process_kernel_options(CLI::App& app, ProcessKernelOptions& o) {
  app.add_option("--policy", o.policy, "weights file (weights/NAME.json, SARL or DSARL)")->required();
  app.add_option("--kernel", o.kernel,
                 "in-memory: quantize --policy now; generated: the kernel built into this program")
      ->check(CLI::IsMember(std::vector<std::string>(std::begin(kKernels), std::end(kKernels))))
      ->capture_default_str();
  o.engine_option =
      app.add_option("--engine", o.engine, "fixed-point kernel, quantized in memory exactly as `dsarl codegen` does")
          ->check(CLI::IsMember({"q16", "q8w16"}))
          ->capture_default_str();
  o.calibration_option = app.add_option("--calibration-episodes", o.calibration_episodes,
                                        "training episodes to calibrate on (both programs must agree)")
                             ->check(CLI::Range(1u, 10000u))
                             ->capture_default_str();
  o.max_humans_option = app.add_option("--max-humans", o.max_humans, "humans the kernel values (nearest first)")
                            ->check(CLI::Range(1, q::kObservationCapacity))
                            ->capture_default_str();
}

fw::DecisionKernel ProcessKernel::kernel() const {
#ifdef DSARL_GENERATED_KERNEL_NAMESPACE
  if (!engine) return {&decide_generated, nullptr};
#endif
  return {&decide_with_engine, engine.get()};
}

#ifdef DSARL_GENERATED_KERNEL_NAMESPACE
namespace {
bool given(const CLI::Option* option) { return option != nullptr && option->count() > 0; }

// The built-in kernel is one fixed quantization of one weights file: a
// different --policy would run silently with the wrong weights.
void adopt_generated_kernel(ProcessKernelOptions& o) {
  namespace kernel = DSARL_GENERATED_KERNEL_NAMESPACE;
  const BuiltInKernel built_in{DSARL_GENERATED_KERNEL_NAME, kernel::kModelFingerprint,    kernel::kPrecision,
                               kernel::kMaxHumans,          kernel::kCalibrationEpisodes, &kernel::decide};
  require_generated_from(built_in, o.policy, model::read_weights_file(o.policy));
  auto mismatch = [](const char* option, const std::string& given_value, const std::string& kernel_value) {
    return std::invalid_argument(std::string("--kernel generated: ") + option + " " + given_value +
                                 ", but the built-in kernel has " + kernel_value +
                                 "; drop the option or use --kernel in-memory");
  };
  if (given(o.engine_option) && o.engine != kernel::kPrecision)
    throw mismatch("--engine", o.engine, kernel::kPrecision);
  if (given(o.calibration_option) && o.calibration_episodes != kernel::kCalibrationEpisodes) {
    throw mismatch("--calibration-episodes", std::to_string(o.calibration_episodes),
                   std::to_string(kernel::kCalibrationEpisodes));
  }
  if (given(o.max_humans_option) && o.max_humans != kernel::kMaxHumans) {
    throw mismatch("--max-humans", std::to_string(o.max_humans), std::to_string(kernel::kMaxHumans));
  }
  o.engine = kernel::kPrecision;
  o.calibration_episodes = kernel::kCalibrationEpisodes;
  o.max_humans = kernel::kMaxHumans;
}
}  // namespace
#endif

void resolve_kernel_options(ProcessKernelOptions& o) {
#ifdef DSARL_GENERATED_KERNEL_NAMESPACE
  if (o.kernel == "generated") adopt_generated_kernel(o);
#else
  (void)o;
#endif
}

ProcessKernel load_process_kernel(ProcessKernelOptions& o) {
  resolve_kernel_options(o);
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
