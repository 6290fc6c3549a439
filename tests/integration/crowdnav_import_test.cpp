// `dsarl import-crowdnav` against CrowdNav itself: make_crowdnav_sarl.py (run
// by /usr/bin/python3 with PyTorch) builds CrowdNav's SARL ValueNetwork with
// its layer names, saves its state_dict with torch.save and computes
// CrowdNav's values for some rows; the real `dsarl` program imports the file
// and `dsarl value` must give the same values and attention weights. Broken
// files must give exit code 2 and one line naming the problem, never a crash.
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "dsarl/model/crowdnav_import.hpp"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr const char* kPython = "/usr/bin/python3";
constexpr double kTolerance = 1e-5;

struct CliRun {
  int code = -1;       // -1: killed by a signal (a crash)
  std::string output;  // stdout and stderr together
};

CliRun run_shell(const std::string& cmd) {
  CliRun r;
  FILE* p = popen((cmd + " 2>&1").c_str(), "r");
  if (p == nullptr) return r;
  char buf[4096];
  std::size_t n = 0;
  while ((n = fread(buf, 1, sizeof buf, p)) > 0) r.output.append(buf, n);
  const int status = pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

CliRun dsarl(const std::string& args) { return run_shell(std::string(DSARL_CLI) + " " + args); }

fs::path temp_dir() {
  static const fs::path d = [] {
    auto p = fs::temp_directory_path() / ("dsarl_crowdnav_import_test_" + std::to_string(::getpid()));
    fs::create_directories(p);
    return p;
  }();
  return d;
}

bool python_has_torch() {
  static const bool ok = run_shell(std::string(kPython) + " -c 'import torch'").code == 0;
  return ok;
}

#define SKIP_WITHOUT_TORCH()                                                                           \
  if (!python_has_torch()) {                                                                           \
    GTEST_SKIP() << kPython                                                                            \
                 << " cannot import torch (apt-get install python3-torch): CrowdNav's network cannot " \
                    "be run, so there is nothing to compare against";                                  \
  }

// Runs the script; returns the .pth path (and rows/expected paths when not corrupt).
fs::path make_model(bool with_om, const std::string& corrupt = "") {
  const fs::path dir = temp_dir();
  const std::string stem = std::string(with_om ? "om_sarl" : "sarl") + (corrupt.empty() ? "" : "_" + corrupt);
  const fs::path pth = dir / (stem + ".pth");
  std::string cmd = std::string(kPython) + " " + DSARL_CROWDNAV_SCRIPT + " --with-om " + (with_om ? "1" : "0") +
                    " --pth " + pth.string();
  if (corrupt.empty()) {
    cmd += " --rows " + (dir / (stem + "_rows.json")).string() + " --expected " +
           (dir / (stem + "_expected.json")).string();
  } else {
    cmd += " --corrupt " + corrupt;
  }
  const CliRun r = run_shell(cmd);
  EXPECT_EQ(r.code, 0) << cmd << "\n" << r.output;
  return pth;
}

json read_json(const fs::path& p) {
  std::ifstream in(p);
  return json::parse(in);
}

// Exit code 2 and exactly one line "dsarl: error: FILE: ..." mentioning every `needles`.
void expect_one_line_error(const CliRun& r, const fs::path& file, const std::vector<std::string>& needles) {
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_EQ(r.output.rfind("dsarl: error: " + file.string() + ": ", 0), 0u) << r.output;
  EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << "not one line:\n" << r.output;
  for (const auto& n : needles)
    EXPECT_NE(r.output.find(n), std::string::npos) << "should mention '" << n << "':\n" << r.output;
}

void check_against_crowdnav(bool with_om) {
  const std::string policy = with_om ? "om-sarl" : "sarl";
  const std::string stem = with_om ? "om_sarl" : "sarl";
  const fs::path dir = temp_dir();
  const fs::path pth = make_model(with_om);
  const fs::path out = dir / (stem + ".json");
  CliRun r = dsarl("import-crowdnav " + pth.string() + " --policy " + policy + " --out " + out.string());
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("wrote " + out.string()), std::string::npos) << r.output;

  const json w = read_json(out);
  const int input_dim = with_om ? 61 : 13;
  EXPECT_EQ(w["format"], "dsarl-weights");
  EXPECT_EQ(w["architecture"]["policy"], "sarl");
  EXPECT_EQ(w["architecture"]["with_local_map"], with_om);
  EXPECT_EQ(w["architecture"]["with_global_state"], true);
  EXPECT_EQ(w["architecture"]["input_dim"], input_dim);
  EXPECT_EQ(w["action_space"]["count"], 81);
  EXPECT_EQ(w["action_space"]["include_stop"], true);
  EXPECT_EQ(w["lookahead"], "oracle");
  EXPECT_DOUBLE_EQ(w["gamma"].get<double>(), 0.9);
  EXPECT_EQ(w["env"]["human_num"], 5);
  EXPECT_EQ(w["provenance"]["source"], "imported-crowdnav");
  EXPECT_NE(w["provenance"]["notes"].get<std::string>().find(pth.filename().string()), std::string::npos);
  EXPECT_EQ(w["tensors"].size(), 22u);  // 11 Linear layers, weight + bias
  EXPECT_EQ(w["tensors"]["mlp1.0.weight"]["shape"], json({150, input_dim}));

  const fs::path rows = dir / (stem + "_rows.json");
  const json expected = read_json(dir / (stem + "_expected.json"));
  ASSERT_EQ(expected["input_dim"], input_dim);
  r = dsarl("value --policy " + out.string() + " --input " + rows.string());
  ASSERT_EQ(r.code, 0) << r.output;
  const json got = json::parse(r.output);
  ASSERT_EQ(got.size(), expected["values"].size());
  ASSERT_EQ(got.size(), 4u);
  double max_value_diff = 0.0, max_alpha_diff = 0.0, min_alpha = 1.0, max_alpha = 0.0;
  for (std::size_t b = 0; b < got.size(); ++b) {
    const double v = got[b]["value"], want = expected["values"][b];
    EXPECT_NEAR(v, want, kTolerance) << policy << " batch element " << b;
    max_value_diff = std::max(max_value_diff, std::fabs(v - want));
    ASSERT_EQ(got[b]["alpha"].size(), 5u);
    for (std::size_t i = 0; i < 5; ++i) {
      const double a = got[b]["alpha"][i], wa = expected["attention"][b][i];
      EXPECT_NEAR(a, wa, kTolerance) << policy << " attention weight [" << b << "][" << i << "]";
      max_alpha_diff = std::max(max_alpha_diff, std::fabs(a - wa));
      min_alpha = std::min(min_alpha, wa);
      max_alpha = std::max(max_alpha, wa);
    }
  }
  // The comparison means something only if the attention is not uniform and values differ.
  EXPECT_GT(max_alpha - min_alpha, 0.1) << "the script's attention is nearly uniform";
  EXPECT_GT(std::fabs(expected["values"][0].get<double>() - expected["values"][1].get<double>()), 1e-3);
  std::printf("[ %s ] max |value - CrowdNav| = %.3g, max |alpha - CrowdNav| = %.3g (tolerance %.0e)\n", policy.c_str(),
              max_value_diff, max_alpha_diff, kTolerance);
  ::testing::Test::RecordProperty("max_value_diff_" + stem, std::to_string(max_value_diff));
}

TEST(CrowdnavImport, SarlValuesEqualCrowdNavs) {
  SKIP_WITHOUT_TORCH();
  check_against_crowdnav(false);
}

TEST(CrowdnavImport, OmSarlValuesEqualCrowdNavs) {
  SKIP_WITHOUT_TORCH();
  check_against_crowdnav(true);
}

TEST(CrowdnavImport, WrongVariantSaysWhichOneItIs) {
  SKIP_WITHOUT_TORCH();
  const fs::path pth = make_model(false, "");
  const CliRun r =
      dsarl("import-crowdnav " + pth.string() + " --policy om-sarl --out " + (temp_dir() / "x.json").string());
  expect_one_line_error(r, pth, {"tensors.mlp1.0.weight", "[150, 13]", "expected [150, 61]", "--policy sarl"});
  EXPECT_FALSE(fs::exists(temp_dir() / "x.json"));
}

TEST(CrowdnavImport, BrokenStateDictsNameTheTensor) {
  SKIP_WITHOUT_TORCH();
  const fs::path out = temp_dir() / "broken.json";
  struct Case {
    const char* corrupt;
    std::vector<std::string> needles;
  };
  const std::vector<Case> cases = {
      {"wrong_shape", {"tensors.mlp2.2.weight", "shape [40, 100]", "expected [50, 100]"}},
      {"missing", {"tensors.mlp3.6.bias", "missing"}},
      {"extra", {"tensors.mlp4.0.weight", "not a tensor of a sarl model"}},
      {"not_dict", {"not a state_dict", "a list"}},
      {"not_tensor", {"tensors.mlp1.0.bias", "a string, not a tensor"}},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.corrupt);
    const fs::path pth = make_model(false, c.corrupt);
    const CliRun r = dsarl("import-crowdnav " + pth.string() + " --policy sarl --out " + out.string());
    expect_one_line_error(r, pth, c.needles);
    EXPECT_FALSE(fs::exists(out));
  }
}

TEST(CrowdnavImport, TruncatedAndForeignFilesAreClearErrors) {
  SKIP_WITHOUT_TORCH();
  const fs::path good = make_model(false);
  std::ifstream in(good, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ASSERT_GT(bytes.size(), 1000u);
  const fs::path dir = temp_dir();
  const fs::path out = dir / "bad.json";
  struct Case {
    std::string name, content;
    std::vector<std::string> needles;
  };
  std::mt19937 rng(3);
  std::string noise(5000, '\0');
  for (char& ch : noise) ch = static_cast<char>(rng() & 0xffu);
  noise[0] = 'x';
  const std::vector<Case> cases = {
      {"truncated_half.pth", bytes.substr(0, bytes.size() / 2), {"not a readable torch.save zip file"}},
      {"truncated_tail.pth", bytes.substr(0, bytes.size() - 10), {"not a readable torch.save zip file"}},
      {"truncated_head.pth", bytes.substr(0, 100), {"not a readable torch.save zip file"}},
      {"empty.pth", "", {"not a torch.save file (0 bytes)"}},
      {"noise.pth", noise, {"not a torch.save file (no zip header)"}},
      {"zip_noise.pth", "PK\x03\x04" + noise, {"not a readable torch.save zip file"}},
      {"legacy.pth", std::string("\x80\x02", 2) + "legacy pickle", {"legacy torch.save format"}},
      {"weights.json.pth", R"({"format": "dsarl-weights"})", {"no zip header"}},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    const fs::path p = dir / c.name;
    std::ofstream(p, std::ios::binary) << c.content;
    const CliRun r = dsarl("import-crowdnav " + p.string() + " --policy sarl --out " + out.string());
    expect_one_line_error(r, p, c.needles);
    EXPECT_FALSE(fs::exists(out));
  }
  // A missing file is a usage error from the option check.
  const CliRun r =
      dsarl("import-crowdnav " + (dir / "nonexistent.pth").string() + " --policy sarl --out " + out.string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("nonexistent.pth"), std::string::npos) << r.output;
  EXPECT_EQ(dsarl("import-crowdnav " + good.string() + " --policy lm-sarl --out " + out.string()).code, 2);
  EXPECT_EQ(dsarl("import-crowdnav " + good.string() + " --policy sarl").code, 2);  // --out is required
  const CliRun help = dsarl("import-crowdnav --help");
  EXPECT_EQ(help.code, 0);
  EXPECT_NE(help.output.find("om-sarl"), std::string::npos) << help.output;
}

// The library itself, in process: any truncation or corrupted byte of a good
// file ends in a ModelError (or, for a byte inside the float data, a valid
// model), never another exception or a crash.
TEST(CrowdnavImport, CorruptedBytesNeverCrash) {
  SKIP_WITHOUT_TORCH();
  const fs::path good = make_model(false);
  std::ifstream in(good, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ASSERT_NO_THROW(dsarl::model::import_crowdnav_sarl(good.string(), false));
  const fs::path p = temp_dir() / "fuzz.pth";
  std::mt19937 rng(11);
  int errors = 0, accepted = 0;
  auto attempt = [&](const std::string& content, const std::string& what) {
    std::ofstream(p, std::ios::binary | std::ios::trunc) << content;
    try {
      dsarl::model::import_crowdnav_sarl(p.string(), false);
      ++accepted;
    } catch (const dsarl::model::ModelError& e) {
      ++errors;
      const std::string m = e.what();
      EXPECT_EQ(m.find('\n'), std::string::npos) << what << ": " << m;
      EXPECT_EQ(m.rfind(p.string() + ": ", 0), 0u) << what << ": " << m;
    } catch (const std::exception& e) {
      ADD_FAILURE() << what << ": not a ModelError: " << e.what();
    }
  };
  for (int k = 1; k < 60; ++k)
    attempt(bytes.substr(0, bytes.size() * k / 60), "truncated at " + std::to_string(k) + "/60");
  // Flip bytes in the pickle and the zip directory (the start and end of the
  // file), where a bad byte changes structure, and anywhere.
  for (int k = 0; k < 300; ++k) {
    std::string b = bytes;
    std::size_t at = 0;
    if (k % 3 == 0)
      at = rng() % std::min<std::size_t>(b.size(), 2400);
    else if (k % 3 == 1)
      at = b.size() - 1 - rng() % std::min<std::size_t>(b.size(), 3000);
    else
      at = rng() % b.size();
    b[at] = static_cast<char>(b[at] ^ static_cast<char>(1u + rng() % 255u));
    attempt(b, "byte " + std::to_string(at) + " changed");
  }
  EXPECT_GT(errors, 59);
  std::printf("[ fuzz ] %d corrupted files rejected with a ModelError, %d still valid\n", errors, accepted);
}

}  // namespace
