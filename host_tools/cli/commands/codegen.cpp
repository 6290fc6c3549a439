// dsarl codegen: a weights file -> generated C++ (decide() over every
// action) plus its report.
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include "dsarl/codegen/emit.hpp"
#include "dsarl/codegen/float_kernel.hpp"
#include "dsarl/codegen/int16_choice.hpp"
#include "dsarl/codegen/target_stack.hpp"
#include "dsarl/runtime/nn/qpolicy.hpp"
#include "options.hpp"
#include "subcommand.hpp"

namespace dsarl::cli {
namespace {

struct CodegenArgs {
  std::string weights, out, precision = "q16", name;
  int max_humans = 10;
  bool quiet = false, no_stack_bound = false;
  codegen::CalibrationOptions calibration;
  CalibrationArgs calibration_args;
};

// What one emitted kernel costs, for the summary after the files are written.
struct KernelFigures {
  codegen::EmittedFiles files;
  codegen::MacCount macs;
  codegen::Footprint footprint;
};

// The worst-case stack of decide() on Cortex-M4, from the texts about to be written.
void bound_stack(const CodegenArgs& a, codegen::EmitOptions& eopt, const std::string& header,
                 const std::string& source) {
  if (a.no_stack_bound) {
    eopt.stack.not_computed_why = "--no-stack-bound";
    return;
  }
  if (!a.quiet)
    std::fprintf(stderr, "codegen: bounding decide()'s stack on Cortex-M4 (arm-none-eabi-g++, a few seconds)\n");
  eopt.stack = codegen::target_stack_bound(eopt.name, header, source, codegen::cortex_m4_toolchain());
}

KernelFigures emit_float(const CodegenArgs& a, const model::Model& m, codegen::EmitOptions& eopt) {
  const auto ft = codegen::float_tables(m, a.max_humans);
  bound_stack(a, eopt, codegen::generated_header(*ft, eopt), codegen::generated_source(*ft, eopt));
  KernelFigures k{codegen::emit(*ft, eopt, a.out), codegen::count_macs(*ft, 5), codegen::footprint(*ft)};
  std::printf("%s: %s float32, %d actions, no calibration\n", eopt.name.c_str(), model::to_string(ft->kind),
              ft->policy.actions.count);
  return k;
}

KernelFigures emit_fixed(const CodegenArgs& a, const model::Model& m, codegen::EmitOptions& eopt) {
  const auto qp = quantized_tables(m, a.precision, a.calibration, a.max_humans, a.quiet);
  const codegen::Calibration& cal = qp->calibration;
  bound_stack(a, eopt, codegen::generated_header(*qp, eopt), codegen::generated_source(*qp, eopt));
  KernelFigures k{codegen::emit(*qp, eopt, a.out), codegen::count_macs(*qp, 5), codegen::footprint(*qp)};
  std::printf("%s: %s %s, %d actions, %u calibration decisions\n", eopt.name.c_str(), model::to_string(qp->kind),
              a.precision.c_str(), qp->policy.actions.count, cal.decisions);
  if (qp->precision == codegen::Precision::kQ8W16) {
    std::printf("int16 weights in: %s (%s)\n", codegen::layer_list(cal.options.int16_layers, ", ").c_str(),
                cal.int16_trials.empty() ? "as given"
                                         : "chosen on the calibration decisions; the report lists the builds measured");
  }
  return k;
}

void print_summary(const KernelFigures& k, const codegen::EmitOptions& eopt) {
  std::printf("MACs per decision with 5 humans: %lld naive, %lld executed (%.2fx fewer)\n",
              static_cast<long long>(k.macs.naive), static_cast<long long>(k.macs.executed),
              static_cast<double>(k.macs.naive) / static_cast<double>(k.macs.executed));
  std::printf("flash %lld bytes (weights %lld), static RAM %lld bytes\n",
              static_cast<long long>(k.footprint.flash_bytes), static_cast<long long>(k.footprint.weight_bytes),
              static_cast<long long>(k.footprint.workspace_bytes));
  if (eopt.stack.computed) {
    std::printf("worst-case stack of decide() on Cortex-M4: %lld bytes (call-graph bound, %s)\n",
                static_cast<long long>(eopt.stack.bound.bytes), eopt.stack.compiler.c_str());
  } else {
    std::printf("worst-case stack of decide() on Cortex-M4: not computed (%s)\n", eopt.stack.not_computed_why.c_str());
  }
  std::printf("wrote %s\nwrote %s\nwrote %s\nwrote %s\n", k.files.header.c_str(), k.files.source.c_str(),
              k.files.report_md.c_str(), k.files.report_json.c_str());
}

int run(CodegenArgs& a) {
  apply_int16_options(a.calibration_args, a.precision == "q8w16", "applies to --precision q8w16 only", a.calibration);
  const std::string bytes = model::read_weights_file(a.weights);  // one read: the model and its fingerprint
  const model::Model m = model::parse_model(bytes, a.weights);
  codegen::EmitOptions eopt;
  eopt.source = a.weights;
  eopt.fingerprint = codegen::fingerprint_of(bytes);
  eopt.name = codegen::identifier_from(
      a.name.empty() ? std::filesystem::path(a.weights).stem().string() + "_" + a.precision : a.name);
  const KernelFigures k = a.precision == "float" ? emit_float(a, m, eopt) : emit_fixed(a, m, eopt);
  print_summary(k, eopt);
  return 0;
}

}  // namespace

Subcommand add_codegen(CLI::App& dsarl) {
  CLI::App* cmd = dsarl.add_subcommand(
      "codegen",
      "convert a weights file into generated fixed-point (or float32) C++ (decide() over every action) plus a report");
  auto a = std::make_shared<CodegenArgs>();
  cmd->add_option("weights", a->weights, "weights file (SARL or DSARL)")->required()->check(CLI::ExistingFile);
  cmd->add_option("--out", a->out, "output directory for NAME.hpp, NAME.cpp, NAME_report.md and NAME_report.json")
      ->required();
  cmd->add_option("--precision", a->precision,
                  "q16 (int16 weights), q8w16 (int8 weights where calibration allows, see --int16-layers; int16 "
                  "activations) or float (float32 weights and "
                  "arithmetic, for boards with an FPU; no calibration)")
      ->check(CLI::IsMember({"q16", "q8w16", "float"}))
      ->capture_default_str();
  cmd->add_option("--name", a->name, "C++ name of the kernel (default: weights file stem + _ + precision)");
  cmd->add_option("--max-humans", a->max_humans, "humans the kernel values; with more in view it takes the nearest")
      ->check(CLI::Range(1, q::kObservationCapacity))
      ->capture_default_str();
  add_calibration_options(cmd, a->calibration_args, a->calibration);
  cmd->add_flag("--no-stack-bound", a->no_stack_bound,
                "skip the report's worst-case stack of decide() on Cortex-M4 (by default the kernel is compiled "
                "with arm-none-eabi-g++, when installed, and its call graph bounded)");
  cmd->add_flag("--quiet", a->quiet, "no progress line");
  return {cmd, [a] { return run(*a); }};
}

}  // namespace dsarl::cli
