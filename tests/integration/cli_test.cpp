// Runs the real `dsarl` program: bad arguments and configs give clear errors
// and exit codes (2 usage/config, 1 runtime), good ones produce the outputs.
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "../unit/can_examples.hpp"
#include "dsarl/bus/candump_log.hpp"
#include "dsarl/evaluation/eval.hpp"
#include "dsarl/evaluation/fil.hpp"
#include "dsarl/runtime/can/can_protocol.hpp"

namespace {

struct CliRun {
  int code = -1;
  std::string output;  // stdout and stderr together
};

CliRun run_program(const std::string& program, const std::string& args) {
  const std::string cmd = program + " " + args + " 2>&1";
  CliRun r;
  FILE* p = popen(cmd.c_str(), "r");
  if (p == nullptr) return r;
  char buf[4096];
  std::size_t n = 0;
  while ((n = fread(buf, 1, sizeof buf, p)) > 0) r.output.append(buf, n);
  const int status = pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;  // -1: killed by a signal (a crash)
  return r;
}

CliRun run(const std::string& args) { return run_program(DSARL_CLI, args); }

std::filesystem::path temp_dir() {
  static const std::filesystem::path d = [] {
    auto p = std::filesystem::temp_directory_path() / ("dsarl_cli_test_" + std::to_string(::getpid()));
    std::filesystem::create_directories(p);
    return p;
  }();
  return d;
}

void expect_usage_error(const std::string& args, const std::string& must_mention) {
  const CliRun r = run(args);
  EXPECT_EQ(r.code, 2) << args << "\n" << r.output;
  EXPECT_NE(r.output.find(must_mention), std::string::npos) << args << " should mention '" << must_mention << "':\n"
                                                            << r.output;
}

TEST(Cli, HelpAndVersion) {
  CliRun r = run("--help");
  EXPECT_EQ(r.code, 0);
  EXPECT_NE(r.output.find("eval"), std::string::npos);
  EXPECT_NE(r.output.find("sim"), std::string::npos);
  r = run("eval --help");
  EXPECT_EQ(r.code, 0);
  EXPECT_NE(r.output.find("--setting"), std::string::npos);
  EXPECT_EQ(run("--version").code, 0);
}

TEST(Cli, BadArgumentsNameTheArgumentAndTheAllowedValues) {
  expect_usage_error("", "subcommand");
  expect_usage_error("frobnicate", "frobnicate");
  expect_usage_error("eval --setting sideways", "--setting");
  expect_usage_error("eval --setting sideways", "visible");
  expect_usage_error("eval --policy sarl9", "--policy");
  expect_usage_error("eval --reward generous", "crowdnav");
  expect_usage_error("eval --cases 0", "--cases");
  expect_usage_error("eval --cases abc", "--cases");
  expect_usage_error("eval --cases -5", "--cases");
  expect_usage_error("eval --first 499 --cases 2", "exceeds");
  expect_usage_error("eval --first 100 --cases 1 --phase val", "--first");
  expect_usage_error("eval --humans 1000", "--humans");
  expect_usage_error("eval --gamma 2", "--gamma");
  expect_usage_error("eval --json", "--json");
  expect_usage_error("eval --config /nonexistent.json", "/nonexistent.json");
  expect_usage_error("sim", "--case");
  expect_usage_error("sim --case 500", "--first");  // the case index is range-checked too
}

TEST(Cli, BadConfigFilesNameTheFileAndKey) {
  const auto dir = temp_dir();
  std::ofstream(dir / "malformed.json") << "{ \"human_num\": 5, ";
  std::ofstream(dir / "unknown.json") << R"({"humans": 5})";
  std::ofstream(dir / "range.json") << R"({"time_step": -1})";
  expect_usage_error("eval --config " + (dir / "malformed.json").string(), "not valid JSON");
  expect_usage_error("eval --config " + (dir / "unknown.json").string(), "humans: unknown key");
  expect_usage_error("eval --config " + (dir / "range.json").string(), "time_step: must be in");
}

TEST(Cli, UnwritableOutputIsARuntimeError) {
  const CliRun r = run("eval --cases 1 --quiet --json /nonexistent/dir/out.json");
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find("/nonexistent/dir/out.json"), std::string::npos);
}

TEST(Cli, EvalPrintsTheRowAndWritesJson) {
  const auto json_path = temp_dir() / "eval.json";
  const CliRun r =
      run("eval --policy orca --setting invisible --cases 4 --first 2 --quiet --json " + json_path.string());
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("Success"), std::string::npos);
  EXPECT_NE(r.output.find("ORCA"), std::string::npos);
  std::ifstream in(json_path);
  const nlohmann::json j = nlohmann::json::parse(in);
  for (const char* k : {"success", "collision", "timeout", "nav_time", "reward"}) {
    EXPECT_TRUE(j["summary"].contains(k)) << k;
  }
  ASSERT_EQ(j["cases"].size(), 4u);
  EXPECT_EQ(j["cases"][0]["index"], 2);
  EXPECT_EQ(j["cases"][0]["seed"], 1002);
  for (const auto& c : j["cases"]) {
    const std::string o = c["outcome"];
    EXPECT_TRUE(o == "success" || o == "collision" || o == "timeout") << o;
    EXPECT_GT(c["time"].get<double>(), 0.0);
  }
  const double s = j["summary"]["success"], col = j["summary"]["collision"], t = j["summary"]["timeout"];
  EXPECT_NEAR(s + col + t, 1.0, 1e-12);
}

TEST(Cli, SimWritesTrajectoryAndFigure) {
  const auto csv = temp_dir() / "traj.csv";
  const auto svg = temp_dir() / "traj.svg";
  const CliRun r = run("sim --case 0 --setting visible --trajectory " + csv.string() + " --figure " + svg.string());
  ASSERT_EQ(r.code, 0) << r.output;
  std::ifstream c(csv);
  std::string header, first;
  std::getline(c, header);
  std::getline(c, first);
  EXPECT_EQ(header.rfind("t,robot_px,robot_py,robot_vx,robot_vy,h0_px", 0), 0u) << header;
  EXPECT_EQ(first.rfind("0,0,-4,", 0), 0u) << first;  // t = 0, robot at its start
  std::stringstream s;
  s << std::ifstream(svg).rdbuf();
  EXPECT_NE(s.str().find("<svg"), std::string::npos);
  EXPECT_NE(s.str().find("Robot"), std::string::npos);
  EXPECT_NE(s.str().find("</svg>"), std::string::npos);
}

// `dsarl decode` on a log our writer made: names, units, CRC verdicts, the
// summary; --node filters; a malformed log fails in one line naming FILE:LINE.
TEST(CliStudy, PrintsSeedRowsMeansAndAVerdict) {
  const std::string w = std::string(DSARL_WEIGHTS_DIR) + "/";
  const CliRun r = run("study --quiet --cases 3 --bootstrap 200 --method DSARL=" + w + "dsarl_invisible.json," + w +
                       "dsarl_invisible.json --method SARL=" + w + "sarl_invisible.json");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("| DSARL | 2 | "), std::string::npos) << r.output;  // mean ± sd over the two
  EXPECT_NE(r.output.find("| SARL | " + w + "sarl_invisible.json | "), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("DSARL against SARL, case by case"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("**Verdict:** "), std::string::npos) << r.output;
  expect_usage_error("study --method DSARL", "--method: expected NAME=WEIGHTS");
  expect_usage_error("study --method DSARL=/no/such.json", "cannot read /no/such.json");
  expect_usage_error("study --method A=" + w + "sarl_invisible.json --bootstrap 5", "--bootstrap");
}

TEST(CliDecode, PrintsFramesWithUnitsAndASummary) {
  namespace can = dsarl::can;
  const std::string log = (temp_dir() / "bus.log").string();
  {
    dsarl::sim::CandumpLogWriter w(log);
    can::Frame frames[8];
    const int n = can::encode_snapshot(1, can::test::protocol_example_snapshot(), true, frames, 8);
    for (int k = 0; k < n; ++k) w.write(0.001 * k, frames[k]);
    w.write(0.01, can::encode_command(1, can::VelocityCommand{250, -100, 17, 9, 0, can::CommandMode::kPolicy}));
    can::Frame bad = can::encode_command(2, can::VelocityCommand{});
    bad.data[7] ^= 0xFF;
    w.write(0.02, bad);
    w.write(0.03, can::encode_reset(2));
  }
  CliRun r = run("decode " + log);
  ASSERT_EQ(r.code, 0) << r.output;
  for (const char* expected :
       {"RobotMotion node 1 (FD): robot records", "RobotTheta=1.5708 rad", "HumanVx=-0.500 m/s",
        "snapshot of 3 robot + 2 human records, crc ok", "VelocityCommand node 1: CmdVx=0.250 m/s CmdVy=-0.100 m/s",
        "; crc ok", "VelocityCommand node 2:", "crc BAD (expected 0x", "Reset node 2:", "valid reset",
        "summary: 6 frames read", "  VelocityCommand         2      1\n"}) {
    EXPECT_NE(r.output.find(expected), std::string::npos) << "missing: " << expected << "\n" << r.output;
  }
  r = run("decode " + log + " --node 2");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(r.output.find("node 1"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("summary: 6 frames read, 2 of node 2"), std::string::npos) << r.output;

  const auto malformed = temp_dir() / "malformed.log";
  std::ofstream(malformed) << "(0000000000.000000) vcan0 011#5253542100000047\n(0000000000.1) vcan0 011#00\n";
  r = run("decode " + malformed.string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find(malformed.string() + ":2: "), std::string::npos) << r.output;
  EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << "one line:\n" << r.output;
  expect_usage_error("decode /nonexistent/bus.log", "/nonexistent/bus.log");
  expect_usage_error("decode " + log + " --node 16", "--node");
  expect_usage_error("decode", "LOG");
}

// A shipped weights file.
std::string weights_file(const std::string& name) { return std::string(DSARL_WEIGHTS_DIR) + "/" + name; }

}  // namespace

#ifdef DSARL_HAVE_TORCH
// Training through the real program: a run split by a checkpoint and resumed
// in a new process gives exactly the weights of the uninterrupted run.
TEST(CliTrain, ResumedRunEqualsTheUninterruptedOne) {
  const auto dir = temp_dir();
  std::ofstream(dir / "tiny.json")
      << R"({"il_episodes": 30, "il_epochs": 5, "rl_episodes": 6, "train_batches": 3, "batch_size": 50,)"
      << R"( "val_cases": 2, "evaluation_interval": 3, "target_update_interval": 2, "checkpoint_interval": 2, "capacity": 3000})";
  const std::string common =
      "train --policy dsarl --seed 5 --quiet --mlp1 32,16 --mlp2 16,16 --attention 16,1 "
      "--attention2 16,1 --mlp3 32,1 --schedule " +
      (dir / "tiny.json").string();
  CliRun r = run(common + " --out " + (dir / "whole.json").string());
  ASSERT_EQ(r.code, 0) << r.output;
  r = run(common + " --out " + (dir / "split.json").string() + " --stop-at-episode 3");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("stopped early"), std::string::npos) << r.output;
  r = run(common + " --out " + (dir / "split.json").string() + " --resume");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("resumed from"), std::string::npos) << r.output;
  std::ifstream a(dir / "whole.json"), b(dir / "split.json");
  const auto ja = nlohmann::json::parse(a), jb = nlohmann::json::parse(b);
  EXPECT_EQ(ja["tensors"], jb["tensors"]);
  // The trained model evaluates.
  r = run("eval --quiet --cases 2 --policy " + (dir / "whole.json").string());
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("DSARL"), std::string::npos) << r.output;
  // Resuming with other options is refused.
  r = run("train --policy dsarl --seed 6 --quiet --schedule " + (dir / "tiny.json").string() + " --out " +
          (dir / "split.json").string() + " --resume");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("other options"), std::string::npos) << r.output;
}

// dsarl distill: a narrow student fits the shipped DSARL teacher's values
// (the loss falls), its card says where it came from, and a run stopped
// after a round resumes to the same weights, bit for bit.
TEST(CliDistill, StudentFitsTheTeacherAndResumesBitForBit) {
  const auto dir = temp_dir();
  std::ofstream(dir / "tiny.json") << R"({"rounds": 2, "episodes_per_round": 3, "epochs_per_round": 3,)"
                                   << R"( "batch_states": 8, "val_cases": 2})";
  const std::string teacher = weights_file("dsarl_invisible.json");
  const std::string common = "distill --teacher " + teacher +
                             " --seed 4 --quiet --mlp1 32,16 --mlp2 16,16 --attention 16,1 --attention2 16,1 "
                             "--mlp3 32,1 --schedule " +
                             (dir / "tiny.json").string();
  CliRun r = run(common + " --out " + (dir / "whole.json").string());
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("student finished: 2 rounds"), std::string::npos) << r.output;
  r = run(common + " --out " + (dir / "split.json").string() + " --stop-after-round 1");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("stopped early"), std::string::npos) << r.output;
  r = run(common + " --out " + (dir / "split.json").string() + " --resume");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("resumed from"), std::string::npos) << r.output;
  std::ifstream a(dir / "whole.json"), b(dir / "split.json");
  const auto ja = nlohmann::json::parse(a), jb = nlohmann::json::parse(b);
  EXPECT_EQ(ja["tensors"], jb["tensors"]);

  // The student is the narrow network, and its card names the teacher, the
  // cases it used and the validation that chose it.
  EXPECT_EQ(ja["architecture"]["mlp1"], nlohmann::json::array({32, 16}));
  EXPECT_EQ(ja["provenance"]["source"], "distilled");
  const auto notes = nlohmann::json::parse(ja["provenance"]["notes"].get<std::string>());
  EXPECT_NE(notes["teacher"]["weights"].get<std::string>().find(teacher + " (fingerprint "), std::string::npos);
  EXPECT_EQ(notes["train_cases_used"], 6);
  EXPECT_EQ(notes["validation"].size(), 2u);
  EXPECT_EQ(notes["weights_from"]["selected"], "best validation reward");
  // Fitting, not just running: the last epoch's loss is far below the first's.
  EXPECT_LT(notes["loss_last_epoch"].get<double>(), 0.5 * notes["loss_first_epoch"].get<double>()) << notes.dump();
  r = run("eval --quiet --cases 2 --policy " + (dir / "whole.json").string());
  EXPECT_EQ(r.code, 0) << r.output;

  // Bad input names what to fix.
  r = run(common + " --out " + (dir / "other.json").string() + " --resume");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("no checkpoint"), std::string::npos) << r.output;
  r = run("distill --teacher " + teacher +
          " --quiet --seed 5 --mlp1 32,16 --mlp2 16,16 --attention 16,1 "
          "--attention2 16,1 --mlp3 32,1 --schedule " +
          (dir / "tiny.json").string() + " --out " + (dir / "split.json").string() + " --resume");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("other options"), std::string::npos) << r.output;
  r = run("distill --quiet --teacher " + weights_file("cadrl_invisible.json") + " --out " + (dir / "c.json").string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("distillation takes a sarl or dsarl teacher"), std::string::npos) << r.output;
  r = run("distill --quiet --teacher " + teacher + " --mlp3 32,2 --out " + (dir / "c.json").string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("--mlp3"), std::string::npos) << r.output;
  std::ofstream(dir / "bad.json") << R"({"rounds": 0})";
  r = run("distill --quiet --teacher " + teacher + " --schedule " + (dir / "bad.json").string() + " --out " +
          (dir / "c.json").string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("distill_schedule.rounds: must be in [1, 1000]"), std::string::npos) << r.output;
}

// --init-weights: a fine-tuning stage starts RL from a trained file's
// weights (no imitation), on train cases after the file's, and resumes.
TEST(CliTrain, FineTuningStartsFromTheGivenWeights) {
  const auto dir = temp_dir();
  std::ofstream(dir / "ft_base.json")
      << R"({"il_episodes": 20, "il_epochs": 2, "rl_episodes": 2, "train_batches": 2, "batch_size": 50,)"
      << R"( "val_cases": 2, "evaluation_interval": 2, "capacity": 400})";
  // A narrow SARL: the fine-tuning runs below inherit its widths, and every
  // refill and validation episode is cheap under ASan.
  CliRun r =
      run("train --policy sarl --seed 3 --quiet --mlp1 32,16 --mlp2 16,16 --attention 16,1 --mlp3 32,1 "
          "--schedule " +
          (dir / "ft_base.json").string() + " --out " + (dir / "ft_a.json").string());
  ASSERT_EQ(r.code, 0) << r.output;
  auto load = [&](const char* name) {
    std::ifstream in(dir / name);
    return nlohmann::json::parse(in);
  };
  const auto a = load("ft_a.json");
  const auto a_notes = nlohmann::json::parse(a["provenance"]["notes"].get<std::string>());
  EXPECT_EQ(a_notes["train_cases_used"], 20 + 2 + 400 / 20 + 5);  // IL + RL + refill budget

  // No RL episode: the written weights are the initial ones, bit for bit, and
  // the first validation is the initial model's last.
  std::ofstream(dir / "ft_none.json") << R"({"rl_episodes": 0, "val_cases": 2, "batch_size": 50, "capacity": 400})";
  r = run("train --init-weights " + (dir / "ft_a.json").string() + " --quiet --schedule " +
          (dir / "ft_none.json").string() + " --out " + (dir / "ft_b.json").string());
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("from " + (dir / "ft_a.json").string() + " (no IL)"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("replay memory refilled"), std::string::npos) << r.output;
  const auto b = load("ft_b.json");
  EXPECT_EQ(b["tensors"], a["tensors"]);
  EXPECT_EQ(b["architecture"], a["architecture"]);
  const auto b_notes = nlohmann::json::parse(b["provenance"]["notes"].get<std::string>());
  EXPECT_EQ(b_notes["validation"][0]["reward"], a_notes["validation"].back()["reward"]);
  EXPECT_NE(b_notes["initialized_from"]["weights"].get<std::string>().find("ft_a.json (fingerprint "),
            std::string::npos);
  EXPECT_EQ(b_notes["initialized_from"]["notes"]["train_cases_used"], a_notes["train_cases_used"]);

  // With RL episodes the weights move; split and resumed, the run is the same.
  std::ofstream(dir / "ft_rl.json")
      << R"({"rl_episodes": 4, "train_batches": 2, "batch_size": 50, "val_cases": 2, "evaluation_interval": 2,)"
      << R"( "checkpoint_interval": 1, "capacity": 400, "epsilon_start": 0.05, "epsilon_end": 0.05})";
  const std::string fine = "train --init-weights " + (dir / "ft_a.json").string() + " --seed 4 --quiet --schedule " +
                           (dir / "ft_rl.json").string();
  r = run(fine + " --out " + (dir / "ft_whole.json").string());
  ASSERT_EQ(r.code, 0) << r.output;
  r = run(fine + " --out " + (dir / "ft_split.json").string() + " --stop-at-episode 2");
  ASSERT_EQ(r.code, 0) << r.output;
  r = run(fine + " --out " + (dir / "ft_split.json").string() + " --resume");
  ASSERT_EQ(r.code, 0) << r.output;
  const auto whole = load("ft_whole.json");
  EXPECT_NE(whole["tensors"], a["tensors"]);
  EXPECT_EQ(load("ft_split.json")["tensors"], whole["tensors"]);
  const auto w_notes = nlohmann::json::parse(whole["provenance"]["notes"].get<std::string>());
  // Its cases start after the initial model's fill: 47 + 25 (fill) + 4 RL + 25.
  EXPECT_EQ(w_notes["train_cases_used"], a_notes["train_cases_used"].get<int>() + 25 + 4 + 25);

  // The file fixes the network: contradicting options are usage errors naming them.
  expect_usage_error("train --init-weights " + (dir / "ft_a.json").string() + " --policy dsarl --out /tmp/x.json",
                     "drop --policy");
  expect_usage_error("train --init-weights " + (dir / "no_such.json").string() + " --out /tmp/x.json",
                     "--init-weights");
}

// OpenBLAS 0.3.21 takes some CPUs it does not know for a Prescott and runs
// SSE3 kernels (~3x slower here); dsarl re-executes itself with the kernels
// the CPU's flags allow, unless the user chose OPENBLAS_CORETYPE, and notes a
// chosen core narrower than the CPU.
TEST(CliTrain, RunsTheOpenBlasKernelsThisCpuHas) {
  const auto dir = temp_dir();
  std::ofstream(dir / "tiny_blas.json") << R"({"il_episodes": 2, "il_epochs": 1, "rl_episodes": 0, "val_cases": 0})";
  const std::string args = "train --policy sarl --quiet --schedule " + (dir / "tiny_blas.json").string() + " --out " +
                           (dir / "blas.json").string();
  auto core_of = [](const CliRun& r) {
    const std::string key = "[train] OpenBLAS core: ";
    const auto at = r.output.find(key);
    if (at == std::string::npos) return std::string("?");
    return r.output.substr(at + key.size(), r.output.find(',', at) - at - key.size());
  };
  CliRun r = run(args);
  ASSERT_EQ(r.code, 0) << r.output;
  const std::string core = core_of(r);
  ASSERT_NE(core, "?") << r.output;
  if (core == "(none)") {
    GTEST_SKIP() << "libtorch runs without OpenBLAS here";
  }
  __builtin_cpu_init();
  if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) {
    EXPECT_NE(core, "Prescott") << r.output;
  }
  std::ifstream in(dir / "blas.json");
  const auto notes = nlohmann::json::parse(nlohmann::json::parse(in)["provenance"]["notes"].get<std::string>());
  EXPECT_EQ(notes["openblas_core"], core);
  r = run_program(std::string("OPENBLAS_CORETYPE=Prescott ") + DSARL_CLI, args);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(core_of(r), "Prescott") << r.output;
  // The user's choice stands, but when it is narrower than the CPU, a note says so.
  const std::string note = "[train] note: OPENBLAS_CORETYPE=Prescott holds OpenBLAS to Prescott kernels";
  if (__builtin_cpu_supports("avx")) {
    EXPECT_NE(r.output.find(note), std::string::npos) << r.output;
  }
  // OpenBLAS's own choice (or ours, after the re-execution) gets no note.
  r = run_program(std::string("env -u OPENBLAS_CORETYPE ") + DSARL_CLI, args);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(r.output.find("[train] note: OPENBLAS_CORETYPE"), std::string::npos) << r.output;
}

// A checkpoint without its replay memory (dsarl slim-checkpoint), the way a
// run crosses sessions: taken during imitation it resumes bit-identically
// (the demonstrations are collected again); taken during RL the memory is
// refilled from the checkpointed policy and the run finishes a loadable model.
TEST(CliTrain, SlimCheckpointsResume) {
  const auto dir = temp_dir();
  std::ofstream(dir / "tiny_slim.json")
      << R"({"il_episodes": 20, "il_epochs": 30, "rl_episodes": 4, "train_batches": 3, "batch_size": 50,)"
      << R"( "val_cases": 0, "target_update_interval": 2, "checkpoint_interval": 2, "capacity": 300})";
  // One human and 30 epochs: a policy that reaches its goal, so the refill has episodes to store.
  const std::string common =
      "train --policy dsarl --seed 8 --humans 1 --quiet --schedule " + (dir / "tiny_slim.json").string();
  CliRun r = run(common + " --out " + (dir / "slim_whole.json").string());
  ASSERT_EQ(r.code, 0) << r.output;

  // Imitation: stopped after the demonstrations and one epoch.
  const std::string il = common + " --out " + (dir / "slim_il.json").string();
  ASSERT_EQ(run(il + " --max-minutes 1e-9").code, 0);
  r = run(il + " --resume --max-minutes 1e-9");
  ASSERT_EQ(r.code, 0) << r.output;
  ASSERT_NE(r.output.find("(IL epoch 1 of 30 done"), std::string::npos) << r.output;
  const auto full = dir / "slim_il.json.ckpt", slim = dir / "slim_il.slim.ckpt";
  r = run("slim-checkpoint " + full.string() + " --out " + slim.string());
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("replay memory of "), std::string::npos) << r.output;
  EXPECT_LT(std::filesystem::file_size(slim), std::filesystem::file_size(full));
  std::filesystem::remove(full);  // nothing left but the slim one
  r = run(il + " --checkpoint " + slim.string() + " --resume");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("saved without its replay memory"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("demonstrations collected again"), std::string::npos) << r.output;
  {
    std::ifstream a(dir / "slim_whole.json"), b(dir / "slim_il.json");
    EXPECT_EQ(nlohmann::json::parse(a)["tensors"], nlohmann::json::parse(b)["tensors"]);
  }

  // RL: stopped at episode 2, slimmed, resumed to the end.
  const std::string rl = common + " --out " + (dir / "slim_rl.json").string();
  ASSERT_EQ(run(rl + " --stop-at-episode 2").code, 0);
  const auto rl_slim = dir / "slim_rl.slim.ckpt";
  ASSERT_EQ(run("slim-checkpoint " + (dir / "slim_rl.json.ckpt").string() + " --out " + rl_slim.string()).code, 0);
  r = run(rl + " --checkpoint " + rl_slim.string() + " --resume");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("RL episode 2"), std::string::npos) << r.output;
  // The memory (capacity 300, full when saved) is full again.
  EXPECT_NE(r.output.find("replay memory refilled: 300 transitions (300 saved)"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("finished"), std::string::npos) << r.output;
  r = run("eval --quiet --cases 2 --policy " + (dir / "slim_rl.json").string());
  EXPECT_EQ(r.code, 0) << r.output;

  // Bad inputs name what to fix.
  expect_usage_error("slim-checkpoint " + (dir / "tiny_slim.json").string() + " --out " + (dir / "x.ckpt").string(),
                     "not a training checkpoint");
  expect_usage_error("slim-checkpoint " + (dir / "none.ckpt").string() + " --out " + (dir / "x.ckpt").string(),
                     "no such checkpoint");
  expect_usage_error("slim-checkpoint " + rl_slim.string() + " --out " + rl_slim.string(), "must differ");
}

// An imitation phase stopped at epoch boundaries by --max-minutes and resumed
// in new processes continues where it stopped: the same per-epoch losses and
// weights as the uninterrupted run. (A resume that restarted IL would repeat
// the demonstrations and epochs on top of the stopped weights and differ.)
TEST(CliTrain, ResumedImitationEqualsTheUninterruptedOne) {
  const auto dir = temp_dir();
  std::ofstream(dir / "tiny_il.json")
      << R"({"il_episodes": 20, "il_epochs": 4, "rl_episodes": 2, "train_batches": 2, "batch_size": 50,)"
      << R"( "val_cases": 0, "capacity": 3000})";
  const std::string common = "train --policy dsarl --seed 7 --quiet --schedule " + (dir / "tiny_il.json").string();
  CliRun r = run(common + " --out " + (dir / "il_whole.json").string());
  ASSERT_EQ(r.code, 0) << r.output;
  // A limit of 6e-8 s is always over at the first check: each invocation stops
  // at its first boundary (after the demonstrations, then after one epoch each).
  const std::string split = common + " --out " + (dir / "il_split.json").string();
  r = run(split + " --max-minutes 1e-9");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("(IL epoch 0 of 4 done, RL episode 0)"), std::string::npos) << r.output;
  for (int done = 1; done <= 4; ++done) {
    r = run(split + " --resume --max-minutes 1e-9");
    ASSERT_EQ(r.code, 0) << r.output;
    EXPECT_NE(r.output.find("IL resumes at epoch " + std::to_string(done) + " of 4"), std::string::npos) << r.output;
    if (done < 4) {
      EXPECT_NE(r.output.find("(IL epoch " + std::to_string(done) + " of 4 done"), std::string::npos) << r.output;
    }
  }
  // The fifth invocation ran the last epoch, ended IL and stopped before the first RL episode.
  EXPECT_NE(r.output.find("(IL done, RL episode 0)"), std::string::npos) << r.output;
  r = run(split + " --resume");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("IL done, RL episode 0"), std::string::npos) << r.output;
  std::ifstream a(dir / "il_whole.json"), b(dir / "il_split.json");
  const auto ja = nlohmann::json::parse(a), jb = nlohmann::json::parse(b);
  const auto na = nlohmann::json::parse(ja["provenance"]["notes"].get<std::string>());
  const auto nb = nlohmann::json::parse(jb["provenance"]["notes"].get<std::string>());
  ASSERT_EQ(na["il_losses"].size(), 4u) << na.dump();
  EXPECT_EQ(na["il_losses"], nb["il_losses"]);
  EXPECT_EQ(ja["tensors"], jb["tensors"]);
}

TEST(CliTrain, TablesPrintOursBesideThePapersRows) {
  const auto dir = temp_dir() / "tables_weights";
  std::filesystem::create_directories(dir);
  std::ofstream(temp_dir() / "tiny_tables.json")
      << R"({"il_episodes": 20, "il_epochs": 2, "rl_episodes": 0, "val_cases": 0, "batch_size": 50, "capacity": 2000})";
  CliRun r = run("train --policy dsarl --quiet --schedule " + (temp_dir() / "tiny_tables.json").string() + " --out " +
                 (dir / "dsarl_invisible.json").string());
  ASSERT_EQ(r.code, 0) << r.output;
  const auto md = temp_dir() / "tables.md";
  // A hand-written card: --cards adds its generated part and keeps the rest,
  // and a second run replaces that part instead of adding another.
  std::ofstream(dir / "dsarl_invisible.md") << "# Model card\n\nHand-written notes.\n";
  for (int pass = 0; pass < 2; ++pass) {
    r = run("tables --weights " + dir.string() + " --cases 3 --no-oracle --quiet --cards --markdown " + md.string());
    ASSERT_EQ(r.code, 0) << r.output;
  }
  std::stringstream card_text;
  card_text << std::ifstream(dir / "dsarl_invisible.md").rdbuf();
  const std::string card = card_text.str();
  EXPECT_EQ(card.rfind("# Model card\n\nHand-written notes.\n", 0), 0u) << card;
  const std::string begin = "<!-- generated by dsarl tables --cards";
  ASSERT_NE(card.find(begin), std::string::npos) << card;
  EXPECT_EQ(card.find(begin, card.find(begin) + 1), std::string::npos) << card;  // once, after two runs
  EXPECT_NE(card.find("| DSARL | CV |"), std::string::npos) << card;
  EXPECT_NE(card.find("Evaluation (3 test cases"), std::string::npos) << card;  // the count it ran, not a fixed 500
  // The notes' one-value entries are printed; the per-epoch losses are named, not dumped.
  EXPECT_NE(card.find("il_loss_first_epoch = "), std::string::npos) << card;
  EXPECT_NE(card.find("il_losses (2 entries)"), std::string::npos) << card;
  EXPECT_EQ(card.find("\"il_losses\":["), std::string::npos) << card;
  std::stringstream text;
  text << std::ifstream(md).rdbuf();
  const std::string t = text.str();
  EXPECT_NE(t.find("Table 1 (invisible)"), std::string::npos) << t;
  EXPECT_NE(t.find("Table 2 (visible)"), std::string::npos) << t;
  EXPECT_NE(t.find("| DSARL | CV |"), std::string::npos) << t;            // the trained model has a row
  EXPECT_NE(t.find("0.3439"), std::string::npos) << t;                    // beside the paper's DSARL reward
  EXPECT_NE(t.find("SARL | | not trained yet"), std::string::npos) << t;  // missing models are said so

  // A Markdown file that cannot be written is an error naming it, not a silent no-op.
  const std::string unwritable = (temp_dir() / "no_such_dir" / "tables.md").string();
  r = run("tables --weights " + dir.string() + " --cases 1 --no-oracle --quiet --markdown " + unwritable);
  EXPECT_NE(r.code, 0) << r.output;
  EXPECT_NE(r.output.find(unwritable + ": cannot open for writing"), std::string::npos) << r.output;
}

// A narrow network (what fits a microcontroller's period): the widths reach
// the weights file, a resume must ask for the same widths, the codegen
// builds a kernel of those widths, and bad widths are usage errors naming the option.
TEST(CliTrain, LayerWidthsMakeANarrowNetwork) {
  const auto dir = temp_dir();
  std::ofstream(dir / "tiny_narrow.json")
      << R"({"il_episodes": 4, "il_epochs": 2, "rl_episodes": 4, "train_batches": 2, "batch_size": 20,)"
      << R"( "val_cases": 0, "checkpoint_interval": 2, "capacity": 300})";
  const std::string narrow =
      "train --policy dsarl --quiet --mlp1 24,16 --mlp2 16,16 --attention 16,8,1 "
      "--attention2 16,8,1 --mlp3 32,1 --schedule " +
      (dir / "tiny_narrow.json").string() + " --out " + (dir / "narrow.json").string();
  CliRun r = run(narrow + " --stop-at-episode 2");
  ASSERT_EQ(r.code, 0) << r.output;
  r = run(narrow + " --resume");
  ASSERT_EQ(r.code, 0) << r.output;
  std::ifstream in(dir / "narrow.json");
  const nlohmann::json arch = nlohmann::json::parse(in)["architecture"];
  EXPECT_EQ(arch["mlp1"], nlohmann::json({24, 16}));
  EXPECT_EQ(arch["attention2"], nlohmann::json({16, 8, 1}));
  EXPECT_EQ(arch["mlp3"], nlohmann::json({32, 1}));
  // The checkpoint records the widths: resuming with the paper's network is refused.
  const std::string other = "train --policy dsarl --quiet --resume --schedule " + (dir / "tiny_narrow.json").string() +
                            " --out " + (dir / "narrow.json").string();
  r = run(other);
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.output.find("was made with other options"), std::string::npos) << r.output;
  r = run("codegen " + (dir / "narrow.json").string() + " --out " + (dir / "kernel").string() +
          " --name narrow_q16 --precision q16 --max-humans 5 --calibration-episodes 2 --quiet");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_TRUE(std::filesystem::exists(dir / "kernel" / "narrow_q16.cpp"));

  const std::string out = " --out " + (dir / "x.json").string();
  expect_usage_error("train --policy dsarl --mlp1 48,32 --mlp2 32,16" + out, "--mlp2: DSARL averages");
  expect_usage_error("train --policy dsarl --mlp3 5,3" + out, "--mlp3: the last layer must have width 1");
  expect_usage_error("train --policy sarl --attention2 8,1" + out, "--attention2: SARL has no second attention");
  expect_usage_error("train --policy cadrl --mlp1 8" + out, "sarl and dsarl only");
  expect_usage_error("train --policy dsarl --mlp1 0,8" + out, "--mlp1");
  expect_usage_error("train --init-weights " + (dir / "narrow.json").string() + " --mlp1 8,8" + out, "drop --mlp1");
}

TEST(CliTrain, BadScheduleIsAUsageError) {
  const auto dir = temp_dir();
  std::ofstream(dir / "bad_schedule.json") << R"({"il_epocs": 3})";
  expect_usage_error("train --out /tmp/x.json --schedule " + (dir / "bad_schedule.json").string(),
                     "schedule.il_epocs: unknown key");
  expect_usage_error("train --policy transformer --out /tmp/x.json", "--policy");
  expect_usage_error("train", "--out");
  // Refused before any training (the first checkpoint would fail minutes in), in one line.
  expect_usage_error("train --out " + (dir / "no_such_folder" / "x.json").string(), "--out: folder ");
  expect_usage_error("train --out /tmp/x.json --checkpoint " + (dir / "no_such_folder" / "x.ckpt").string(),
                     "--checkpoint: folder ");
}
#endif

namespace {

std::size_t files_in(const std::filesystem::path& dir) {
  if (!std::filesystem::exists(dir)) return 0;
  std::size_t n = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    (void)e;
    ++n;
  }
  return n;
}

}  // namespace

TEST(CliCodegen, WritesKernelAndReport) {
  const auto dir = temp_dir() / "gen_ok";
  const CliRun r = run("codegen " + weights_file("sarl_invisible.json") + " --out " + dir.string() +
                       " --precision q8w16 --int16-layers none --name my_sarl --calibration-episodes 2 --quiet");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("MACs per decision"), std::string::npos) << r.output;
  for (const char* f : {"my_sarl.hpp", "my_sarl.cpp", "my_sarl_report.md", "my_sarl_report.json"}) {
    EXPECT_TRUE(std::filesystem::exists(dir / f)) << f;
  }
  std::ifstream src(dir / "my_sarl.cpp");
  std::stringstream ss;
  ss << src.rdbuf();
  EXPECT_NE(ss.str().find("void decide(const dsarl::q::Observation& observation, dsarl::q::Decision& decision)"),
            std::string::npos);
  EXPECT_NE(ss.str().find("const std::int8_t kMlp1_0_weight"), std::string::npos);  // q8w16: int8 weights in flash

  // The worst-case stack of decide() on Cortex-M4, when the cross compiler
  // is installed (.ci/deps.sh installs it): a bound whose deepest chain
  // starts at the generated decide(), in both reports.
  std::ifstream report_in(dir / "my_sarl_report.json");
  const nlohmann::json footprint = nlohmann::json::parse(report_in)["footprint"];
  if (std::system("command -v arm-none-eabi-g++ > /dev/null 2>&1") == 0) {
    ASSERT_TRUE(footprint["stack_bytes"].is_number_integer()) << footprint.dump();
    EXPECT_GT(footprint["stack_bytes"].get<int>(), 0);
    EXPECT_EQ(footprint["stack_path"][0], "dsarl_generated::my_sarl::decide") << footprint.dump();
    EXPECT_NE(r.output.find("worst-case stack of decide() on Cortex-M4: " +
                            std::to_string(footprint["stack_bytes"].get<int>()) + " bytes"),
              std::string::npos)
        << r.output;
    std::ifstream md(dir / "my_sarl_report.md");
    std::stringstream mds;
    mds << md.rdbuf();
    EXPECT_NE(mds.str().find("Worst-case stack of decide() on Cortex-M4: **" +
                             std::to_string(footprint["stack_bytes"].get<int>()) + " bytes**"),
              std::string::npos)
        << mds.str();
  } else {
    EXPECT_TRUE(footprint["stack_bytes"].is_null());
    EXPECT_NE(footprint["stack_not_computed"].get<std::string>().find("arm-none-eabi-g++ not found"),
              std::string::npos);
  }
  const auto skipped = temp_dir() / "gen_no_stack";
  const CliRun n = run("codegen " + weights_file("sarl_invisible.json") + " --out " + skipped.string() +
                       " --name my_sarl --calibration-episodes 1 --no-stack-bound --quiet");
  ASSERT_EQ(n.code, 0) << n.output;
  EXPECT_NE(n.output.find("worst-case stack of decide() on Cortex-M4: not computed (--no-stack-bound)"),
            std::string::npos)
      << n.output;
}

// --precision float: float32 weights in flash, the float engine, no
// calibration; the same report sections and stack bound as fixed point.
TEST(CliCodegen, FloatWritesKernelAndReport) {
  const auto dir = temp_dir() / "gen_float";
  const CliRun r =
      run("codegen " + weights_file("dsarl_invisible.json") + " --out " + dir.string() + " --precision float --quiet");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("dsarl float32, 80 actions, no calibration"), std::string::npos) << r.output;
  for (const char* f : {"dsarl_invisible_float.hpp", "dsarl_invisible_float.cpp", "dsarl_invisible_float_report.md",
                        "dsarl_invisible_float_report.json"}) {
    EXPECT_TRUE(std::filesystem::exists(dir / f)) << f;
  }
  std::ifstream src(dir / "dsarl_invisible_float.cpp");
  std::stringstream ss;
  ss << src.rdbuf();
  EXPECT_NE(ss.str().find("const float kMlp1_0_weight[9150]"), std::string::npos);  // 150 x 61 float32 in flash
  EXPECT_NE(ss.str().find("dsarl::f::decide(kPolicy, observation, decision, g_workspace);"), std::string::npos);
  std::ifstream report_in(dir / "dsarl_invisible_float_report.json");
  const nlohmann::json report = nlohmann::json::parse(report_in);
  EXPECT_EQ(report["precision"], "float");
  EXPECT_EQ(report["footprint"]["weight_bytes"].get<long long>() % 4, 0);
  if (std::system("command -v arm-none-eabi-g++ > /dev/null 2>&1") == 0) {
    ASSERT_TRUE(report["footprint"]["stack_bytes"].is_number_integer()) << report["footprint"].dump();
    EXPECT_EQ(report["footprint"]["stack_path"][0], "dsarl_generated::dsarl_invisible_float::decide");
  }
}

// `dsarl compare`: the agreement table, and where the largest network error
// happened, so that the worst state can be rerun on its own.
TEST(CliCompare, ReportsAgreementAndWhereTheLargestErrorIs) {
  const auto json = temp_dir() / "compare.json";
  const CliRun r = run("compare --policy " + weights_file("sarl_invisible.json") +
                       " --engines q16 --first 3 --cases 2 --calibration-episodes 2 --quiet --json " + json.string());
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("| q16 |"), std::string::npos) << r.output;
  std::ifstream in(json);
  const nlohmann::json j = nlohmann::json::parse(in);
  ASSERT_EQ(j.size(), 1u);
  EXPECT_EQ(j[0]["engine"], "q16");
  EXPECT_GT(j[0]["decisions"].get<long long>(), 10);
  EXPECT_EQ(j[0]["actions"].get<long long>(), 80 * j[0]["decisions"].get<long long>());
  const nlohmann::json at = j[0]["max_network_error_at"];
  const unsigned worst_case = at["case"].get<unsigned>();
  EXPECT_TRUE(worst_case == 3 || worst_case == 4) << at.dump();
  EXPECT_GT(at["time"].get<double>(), 0.0);
  EXPECT_GE(at["action"].get<int>(), 0);
  EXPECT_LT(at["action"].get<int>(), 80);
  EXPECT_NE(r.output.find("q16: largest error of discount*V at test case " + std::to_string(worst_case) + ", t = "),
            std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("(rerun: --first " + std::to_string(worst_case) + " --cases 1)"), std::string::npos)
      << r.output;
  // Rerunning that one case finds the same maximum there.
  const auto json1 = temp_dir() / "compare1.json";
  const CliRun one =
      run("compare --policy " + weights_file("sarl_invisible.json") + " --engines q16 --first " +
          std::to_string(worst_case) + " --cases 1 --calibration-episodes 2 --quiet --json " + json1.string());
  ASSERT_EQ(one.code, 0) << one.output;
  std::ifstream in1(json1);
  const nlohmann::json j1 = nlohmann::json::parse(in1);
  EXPECT_EQ(j1[0]["max_network_error"].get<double>(), j[0]["max_network_error"].get<double>());
  EXPECT_EQ(j1[0]["max_network_error_at"], at);
  expect_usage_error("compare --policy " + weights_file("sarl_invisible.json") + " --first 499 --cases 5",
                     "exceeds the 500 test cases");
}

// A cross compiler that fails (here a stand-in that exits 1, as one without
// newlib would at link time) fails codegen with the step, the way out and the
// tool's own message, and leaves no partial output.
TEST(CliCodegen, AFailingCrossCompilerFailsClearlyAndWritesNothing) {
  const auto bin = temp_dir() / "fake_arm_bin";
  std::filesystem::create_directories(bin);
  {
    std::ofstream f(bin / "arm-none-eabi-g++");
    f << "#!/bin/sh\necho 'fake compiler: cannot find -lc' >&2\nexit 1\n";
  }
  std::filesystem::permissions(bin / "arm-none-eabi-g++", std::filesystem::perms::owner_all);
  const auto dir = temp_dir() / "gen_fake_compiler";
  const CliRun r = run_program("PATH=" + bin.string() + ":\"$PATH\" " + std::string(DSARL_CLI),
                               "codegen " + weights_file("sarl_invisible.json") + " --out " + dir.string() +
                                   " --calibration-episodes 1 --quiet");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("stack bound: asking the compiler's version failed"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("--no-stack-bound"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("fake compiler: cannot find -lc"), std::string::npos) << r.output;
  EXPECT_EQ(files_in(dir), 0u);
}

TEST(CliCodegen, CorruptedWeightsFailClearlyAndWriteNothing) {
  std::ifstream in(weights_file("dsarl_invisible.json"));
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string text = ss.str();
  struct Case {
    std::string name, content, mention;
  };
  std::string wrong_shape = text;
  const std::size_t at = wrong_shape.find("\"mlp3.0.weight\"");
  ASSERT_NE(at, std::string::npos);
  const std::size_t shape = wrong_shape.find("\"shape\"", at);
  const std::size_t open = wrong_shape.find('[', shape);
  wrong_shape.replace(open, wrong_shape.find(']', open) - open + 1, "[150, 105]");
  const Case cases[] = {
      {"truncated.json", text.substr(0, text.size() / 2), "truncated.json"},
      {"wrong_shape.json", wrong_shape, "mlp3.0.weight"},
      {"not_json.json", "this is not json", "not_json.json"},
  };
  for (const Case& c : cases) {
    const auto file = temp_dir() / c.name;
    std::ofstream(file) << c.content;
    const auto dir = temp_dir() / ("gen_" + c.name);
    const CliRun r = run("codegen " + file.string() + " --out " + dir.string() + " --quiet");
    EXPECT_EQ(r.code, 2) << c.name << "\n" << r.output;
    EXPECT_NE(r.output.find(c.mention), std::string::npos) << c.name << " should mention " << c.mention << ":\n"
                                                           << r.output;
    EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << "one line:\n" << r.output;
    EXPECT_EQ(files_in(dir), 0u) << c.name;
  }
  expect_usage_error(
      "codegen " + weights_file("dsarl_invisible.json") + " --out " + (temp_dir() / "x").string() + " --precision q4",
      "--precision");
}

// --int16-layers: the named MLP keeps int16 weights in the generated tables,
// the report says so, and names the option does not apply to are refused.
TEST(CliCodegen, Int16LayersKeepTheNamedMlpInInt16) {
  const auto dir = temp_dir() / "gen_mixed";
  const CliRun r =
      run("codegen " + weights_file("sarl_invisible.json") + " --out " + dir.string() +
          " --precision q8w16 --int16-layers mlp3 --name mixed --calibration-episodes 1 --no-stack-bound --quiet");
  ASSERT_EQ(r.code, 0) << r.output;
  std::ifstream src(dir / "mixed.cpp");
  std::stringstream ss;
  ss << src.rdbuf();
  EXPECT_NE(ss.str().find("const std::int16_t kMlp3_0_weight"), std::string::npos);
  EXPECT_NE(ss.str().find("const std::int8_t kMlp1_0_weight"), std::string::npos);
  EXPECT_NE(ss.str().find("WeightTypes::kAny"), std::string::npos);
  std::ifstream report_in(dir / "mixed_report.json");
  const nlohmann::json report = nlohmann::json::parse(report_in);
  EXPECT_EQ(report["calibration"]["int16_layers"], nlohmann::json::array({"mlp3"}));
  for (const auto& layer : report["layers"]) {
    const std::string name = layer["name"];
    EXPECT_EQ(layer["weight_type"], name.rfind("mlp3.", 0) == 0 ? "int16" : "int8") << name;
  }

  const std::string sarl = weights_file("sarl_invisible.json");
  expect_usage_error("codegen " + sarl + " --out " + (temp_dir() / "gen_mixed_q16").string() + " --int16-layers mlp2",
                     "q8w16 only");
  expect_usage_error("codegen " + sarl + " --out " + (temp_dir() / "gen_mixed_bad").string() +
                         " --precision q8w16 --int16-layers mlp7 --quiet",
                     "'mlp7'");
  EXPECT_FALSE(std::filesystem::exists(temp_dir() / "gen_mixed_bad" / "gen_mixed_bad.cpp"));
  expect_usage_error("compare --policy " + sarl + " --engines q16 --int16-layers mlp2 --cases 1", "--int16-layers");
  expect_usage_error("eval --policy " + sarl + " --engine q16 --int16-layers mlp2 --cases 1", "--int16-layers");
}

// q8w16's default (--int16-layers auto): the int16 MLPs are chosen on the
// calibration decisions, said on stdout and listed, every build measured,
// in both reports; the tables keep exactly those MLPs in int16.
TEST(CliCodegen, Int16LayersAutoIsTheDefaultAndItsChoiceIsReported) {
  const auto dir = temp_dir() / "gen_auto";
  const CliRun r =
      run("codegen " + weights_file("sarl_invisible.json") + " --out " + dir.string() +
          " --precision q8w16 --int16-target 0.95 --name chosen --calibration-episodes 2 --no-stack-bound --quiet");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("chosen on the calibration decisions"), std::string::npos) << r.output;
  std::ifstream report_in(dir / "chosen_report.json");
  const nlohmann::json report = nlohmann::json::parse(report_in);
  const nlohmann::json& choice = report["calibration"]["int16_choice"];
  EXPECT_EQ(choice["target"], 0.95);
  ASSERT_GE(choice["trials"].size(), 1u) << report["calibration"].dump();
  EXPECT_EQ(choice["trials"][0]["int16_layers"], nlohmann::json::array());  // int8 everywhere first
  const std::vector<std::string> chosen = report["calibration"]["int16_layers"];
  bool listed = false;
  for (const auto& t : choice["trials"]) listed = listed || t["int16_layers"] == nlohmann::json(chosen);
  EXPECT_TRUE(listed) << choice.dump();
  for (const auto& layer : report["layers"]) {
    const std::string name = layer["name"];
    const bool kept = std::find(chosen.begin(), chosen.end(), name.substr(0, name.find('.'))) != chosen.end();
    EXPECT_EQ(layer["weight_type"], kept ? "int16" : "int8") << name;
  }
  std::ifstream md_in(dir / "chosen_report.md");
  std::stringstream md;
  md << md_in.rdbuf();
  EXPECT_NE(md.str().find("(chosen) |"), std::string::npos) << md.str();

  const std::string sarl = weights_file("sarl_invisible.json");
  const std::string out = " --out " + (temp_dir() / "gen_auto_bad").string() + " --precision q8w16 --quiet";
  expect_usage_error("codegen " + sarl + out + " --int16-layers auto,mlp2", "stands alone");
  expect_usage_error("codegen " + sarl + out + " --int16-layers mlp2 --int16-target 0.9", "auto only");
  expect_usage_error("codegen " + sarl + out + " --int16-target 1.5", "--int16-target");
  expect_usage_error("codegen " + sarl + " --out " + (temp_dir() / "gen_auto_q16").string() + " --int16-target 0.9",
                     "q8w16 only");
}

TEST(CliCodegen, EvalEngineRejectsOrcaAndOracle) {
  expect_usage_error("eval --policy orca --engine q16 --cases 1", "--engine");
  expect_usage_error("eval --policy orca --engine float32 --cases 1", "--engine");
  expect_usage_error(
      "eval --policy " + weights_file("sarl_invisible.json") + " --engine q16 --lookahead oracle --cases 1",
      "constant velocity");
}

// dsarl-fil, built around a generated kernel (here the test build's
// dsarl_invisible_q16), runs that code in the firmware and checks it case by
// case against the same weights quantized in memory.
TEST(CliFil, GeneratedKernelInTheFirmwareMatchesTheInMemoryQuantization) {
  const auto json = temp_dir() / "fil_generated.json";
  const CliRun r = run_program(DSARL_FIL_PROGRAM, "--policy " + weights_file("dsarl_invisible.json") +
                                                      " --cases 8 --quiet --json " + json.string());
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("firmware kernel: dsarl_generated::dsarl_invisible_q16"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("case by case: 8 of 8 identical"), std::string::npos) << r.output;
  std::ifstream in(json);
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_EQ(j.at("firmware_kernel"), "generated: dsarl_generated::dsarl_invisible_q16");
  EXPECT_TRUE(j.at("mismatched_cases").empty());
  EXPECT_EQ(j.at("fil").at("cases").size(), 8u);
}

// dsarl-plant --reference-out: the in-process run the vcan suite's guest
// compares with (--expect). Its cases must equal dsarl-fil's firmware in the
// loop (the same generated kernel behind an in-process bus), and --expect
// refuses a file that is not for this run or not a report.
TEST(CliPlant, ReferenceRunEqualsTheFirmwareInTheLoopAndExpectChecksTheFile) {
  const auto reference = temp_dir() / "plant_reference.json";
  const auto fil = temp_dir() / "plant_fil.json";
  const std::string policy = "--policy " + weights_file("dsarl_invisible.json") + " --kernel generated";
  CliRun r = run_program(DSARL_PLANT_PROGRAM, policy + " --first 3 --cases 4 --reference-out " + reference.string());
  ASSERT_EQ(r.code, 0) << r.output;
  r = run_program(DSARL_FIL_PROGRAM, "--policy " + weights_file("dsarl_invisible.json") +
                                         " --first 3 --cases 4 --quiet --no-compare --json " + fil.string());
  ASSERT_EQ(r.code, 0) << r.output;
  std::ifstream rin(reference), fin(fil);
  const nlohmann::json rj = nlohmann::json::parse(rin), fj = nlohmann::json::parse(fin);
  const auto from_plant = dsarl::tools::records_from_json(rj);
  const auto from_fil = dsarl::tools::records_from_json(fj.at("fil"));
  ASSERT_EQ(from_plant.size(), 4u);
  ASSERT_EQ(from_fil.size(), 4u);
  for (std::size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(from_plant[i].index, 3 + i);
    EXPECT_TRUE(dsarl::tools::same_episode(from_plant[i], from_fil[i])) << "case " << from_plant[i].index;
  }
  EXPECT_EQ(rj.at("plant_kernel").at("kernel"), "generated");

  r = run_program(DSARL_PLANT_PROGRAM, policy + " --first 3 --cases 5 --expect " + reference.string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("rerun --reference-out with the same options"), std::string::npos) << r.output;
  const auto broken = temp_dir() / "plant_reference_broken.json";
  std::ofstream(broken) << R"({"cases": [{"index": 3, "seed": 1003, "outcome": "arrived"}]})";
  r = run_program(DSARL_PLANT_PROGRAM, policy + " --first 3 --cases 1 --expect " + broken.string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("case 0: \"outcome\" must be success, collision or timeout"), std::string::npos) << r.output;
  r = run_program(DSARL_PLANT_PROGRAM, policy + " --cases 1 --expect " + reference.string() + " --no-compare");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("excludes"), std::string::npos) << r.output;
}

TEST(CliPlant, GeneratedKernelRefusesOtherWeightsAndKernelOptions) {
  CliRun r = run_program(DSARL_PLANT_PROGRAM,
                         "--policy " + weights_file("sarl_invisible.json") + " --kernel generated --cases 1");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("is not the weights file this program's kernel dsarl_invisible_q16 was generated from"),
            std::string::npos)
      << r.output;
  const std::string policy = "--policy " + weights_file("dsarl_invisible.json") + " --kernel generated --cases 1 ";
  r = run_program(DSARL_PLANT_PROGRAM, policy + "--engine q8w16");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("--engine q8w16, but the built-in kernel has q16"), std::string::npos) << r.output;
  r = run_program(DSARL_PLANT_PROGRAM, policy + "--max-humans 5");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("--max-humans 5, but the built-in kernel has 10"), std::string::npos) << r.output;
  // The kernel's own values are accepted, and recorded as the run's identity.
  const auto reference = temp_dir() / "plant_reference_identity.json";
  r = run_program(DSARL_PLANT_PROGRAM,
                  policy + "--engine q16 --calibration-episodes 5 --reference-out " + reference.string());
  ASSERT_EQ(r.code, 0) << r.output;
  std::ifstream in(reference);
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_EQ(j.at("plant_kernel").at("engine"), "q16");
  EXPECT_EQ(j.at("plant_kernel").at("max_humans"), 10);
  EXPECT_EQ(j.at("plant_kernel").at("calibration_episodes"), 5);
}

TEST(CliFil, GeneratedKernelRefusesOtherWeightsAndKernelOptions) {
  CliRun r = run_program(DSARL_FIL_PROGRAM, "--policy " + weights_file("sarl_invisible.json") + " --cases 1 --quiet");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("is not the weights file this program's kernel dsarl_invisible_q16 was generated from"),
            std::string::npos)
      << r.output;
  r = run_program(DSARL_FIL_PROGRAM, "--policy " + weights_file("dsarl_invisible.json") + " --engine q8w16");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("--engine"), std::string::npos) << r.output;
  r = run_program(DSARL_FIL_PROGRAM, "--policy " + (temp_dir() / "missing.json").string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("missing.json"), std::string::npos) << r.output;
}
