// The golden generated kernel (tests/codegen/golden/): a tiny random DSARL
// through the codegen at q16, q8w16 and float, so that every change to what
// the emitter writes shows in review as a diff of these files.
//   dsarl_codegen_golden check DIR   exit 1 naming the first differing line of each stale file
//   dsarl_codegen_golden write DIR   rewrite them (the CMake target dsarl_update_codegen_golden)
// Nothing in the files depends on the machine: the source is named, not a
// path; there is no date; the stack bound (it depends on the installed
// arm-none-eabi-g++) is left out.
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "dsarl/codegen/compare.hpp"
#include "dsarl/codegen/emit.hpp"
#include "dsarl/codegen/float_kernel.hpp"
#include "dsarl/model/random_init.hpp"

namespace {

using namespace dsarl;

constexpr const char* kRegenerate = "cmake --build --preset release --target dsarl_update_codegen_golden";
constexpr int kMaxHumans = 3;

// Small enough to read: 2x2 one-channel local map, layers 4..8 wide, 8 actions.
model::Model tiny_dsarl() {
  model::Architecture a = model::default_architecture(model::PolicyKind::kDsarl);
  a.local_map.cell_num = 2;
  a.local_map.channels = 1;
  a.mlp1 = {8, 6};
  a.mlp2 = {6, 6};
  a.attention = {6, 1};
  a.attention2 = {6, 1};
  a.mlp3 = {8, 1};
  return model::random_model(a, ActionSpaceSpec{2, 4, false}, sim::WorldConfig{},
                             model::LookaheadMode::kConstantVelocity, 7);
}

struct GoldenFile {
  std::string name, text;
};

codegen::EmitOptions options(const model::Model& m, const std::string& name) {
  codegen::EmitOptions o;
  o.name = name;
  o.source = "random_model(tiny DSARL, seed 7) in tests/codegen/golden_kernel.cpp";
  o.fingerprint = codegen::fingerprint_of(model::to_json(m).dump());
  o.stack.not_computed_why = "golden files: the bound depends on the installed arm-none-eabi-g++";
  return o;
}

template <class Tables>
void add_kernel(std::vector<GoldenFile>& out, const Tables& t, const codegen::EmitOptions& o) {
  out.push_back({o.name + ".hpp", codegen::generated_header(t, o)});
  out.push_back({o.name + ".cpp", codegen::generated_source(t, o)});
  out.push_back({o.name + "_report.md", codegen::report_markdown(t, o)});
  out.push_back({o.name + "_report.json", codegen::report_json(t, o)});
}

std::vector<GoldenFile> golden_files() {
  const model::Model m = tiny_dsarl();
  codegen::CalibrationOptions cal;
  cal.episodes = 2;
  std::vector<GoldenFile> files;
  for (const codegen::Precision p : {codegen::Precision::kQ16, codegen::Precision::kQ8W16}) {
    const auto tables = codegen::quantize_in_memory(m, p, cal, kMaxHumans);
    add_kernel(files, *tables, options(m, std::string("tiny_dsarl_") + codegen::to_string(p)));
  }
  add_kernel(files, *codegen::float_tables(m, kMaxHumans), options(m, "tiny_dsarl_float"));
  return files;
}

bool read_file(const std::string& path, std::string& text) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return false;
  std::ostringstream s;
  s << f.rdbuf();
  text = s.str();
  return true;
}

// "line N: committed '...', emitted '...'" for the first line that differs.
std::string first_difference(const std::string& committed, const std::string& emitted) {
  std::istringstream a(committed), b(emitted);
  std::string la, lb;
  for (int line = 1;; ++line) {
    const bool more_a = static_cast<bool>(std::getline(a, la));
    const bool more_b = static_cast<bool>(std::getline(b, lb));
    if (!more_a && !more_b) return "line endings differ";
    if (!more_a || !more_b || la != lb) {
      return "line " + std::to_string(line) + ":\n    committed: " + (more_a ? la : "(end of file)") +
             "\n    emitted:   " + (more_b ? lb : "(end of file)");
    }
  }
}

int check(const std::string& dir, const std::vector<GoldenFile>& files) {
  int stale = 0;
  for (const GoldenFile& g : files) {
    const std::string path = dir + "/" + g.name;
    std::string committed;
    if (!read_file(path, committed)) {
      std::fprintf(stderr, "golden: %s is missing\n", path.c_str());
      ++stale;
    } else if (committed != g.text) {
      std::fprintf(stderr, "golden: %s is not what the codegen emits now, %s\n", path.c_str(),
                   first_difference(committed, g.text).c_str());
      ++stale;
    }
  }
  if (stale == 0) {
    std::printf("golden: %zu files in %s match the codegen\n", files.size(), dir.c_str());
    return 0;
  }
  std::fprintf(stderr,
               "golden: %d of %zu files differ. If the change to the generated code is intended, regenerate "
               "them with `%s` and commit the diff.\n",
               stale, files.size(), kRegenerate);
  return 1;
}

int write(const std::string& dir, const std::vector<GoldenFile>& files) {
  for (const GoldenFile& g : files) {
    const std::string path = dir + "/" + g.name;
    std::ofstream f(path, std::ios::binary);
    f << g.text;
    f.close();
    if (!f) {
      std::fprintf(stderr, "golden: cannot write %s\n", path.c_str());
      return 1;
    }
  }
  std::printf("golden: wrote %zu files to %s\n", files.size(), dir.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  const std::string mode = argc == 3 ? argv[1] : "";
  if (mode != "check" && mode != "write") {
    std::fprintf(stderr, "usage: dsarl_codegen_golden check|write DIR\n");
    return 2;
  }
  try {
    const std::vector<GoldenFile> files = golden_files();
    return mode == "check" ? check(argv[2], files) : write(argv[2], files);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "golden: error: %s\n", e.what());
    return 1;
  }
}
