// dsarl: the project's command-line tool. Each subcommand is a thin layer over
// a library function in host_tools/ or firmware_sim/.
#include <cstdio>
#include <fstream>
#include <string>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "dsarl/sim/episode.hpp"
#include "dsarl/tools/env_config.hpp"
#include "dsarl/tools/eval.hpp"
#include "dsarl/tools/trajectory_figure.hpp"

namespace {

// Exit codes: 0 success, 1 runtime failure (I/O, scene), 2 bad usage or config.
constexpr int kExitFailure = 1;
constexpr int kExitUsage = 2;

struct WorldArgs {
  std::string setting = "invisible";
  std::string reward = "crowdnav";
  std::string scenario;  // empty: from config (default circle_crossing)
  std::string config_path;
  int humans = -1;
};

void add_world_options(CLI::App* cmd, WorldArgs& w) {
  cmd->add_option("--setting", w.setting, "invisible: humans ignore the robot; visible: humans avoid it too")
      ->check(CLI::IsMember({"invisible", "visible"}))
      ->capture_default_str();
  cmd->add_option("--reward", w.reward, "reward function: crowdnav (env.config) or paper (DSARL eq. 2)")
      ->check(CLI::IsMember({"crowdnav", "paper"}))
      ->capture_default_str();
  cmd->add_option("--scenario", w.scenario, "scenario for every phase (default: the config's, circle_crossing)")
      ->check(CLI::IsMember({"circle_crossing", "square_crossing"}));
  cmd->add_option("--humans", w.humans, "number of humans (default: the config's, 5)")->check(CLI::Range(0, 100));
  cmd->add_option("--config", w.config_path,
                  "world config JSON (keys as CrowdNav's env.config; see README); --setting/--reward/--scenario/--humans "
                  "given on the command line override it")
      ->check(CLI::ExistingFile);
}

dsarl::sim::WorldConfig build_world(const WorldArgs& w, const CLI::App* cmd) {
  dsarl::sim::WorldConfig c;
  if (!w.config_path.empty()) c = dsarl::tools::load_world_config(w.config_path);
  if (w.config_path.empty() || cmd->count("--setting") > 0) c.robot_visible = w.setting == "visible";
  if (w.config_path.empty() || cmd->count("--reward") > 0) {
    c.reward.kind = dsarl::tools::parse_reward_kind(w.reward, "--reward");
  }
  if (!w.scenario.empty()) {
    c.test_scenario = c.train_val_scenario = dsarl::tools::parse_scenario(w.scenario, "--scenario");
  }
  if (w.humans >= 0) c.human_num = w.humans;
  dsarl::sim::validate(c);
  return c;
}

void write_json_file(const std::string& path, const nlohmann::json& j) {
  std::ofstream out(path, std::ios::trunc);
  if (!out) throw std::runtime_error(path + ": cannot open for writing");
  out << j.dump(2) << "\n";
  if (!out) throw std::runtime_error(path + ": write failed");
}

std::string method_name(const std::string& policy) {
  if (policy == "orca") return "ORCA";
  return policy;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"dsarl: DSARL crowd navigation, from the crowd world to microcontroller kernels"};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string("dsarl ") + "0.1.0");

  // eval
  CLI::App* eval = app.add_subcommand("eval", "evaluate a robot policy over CrowdNav's test cases and print the table row");
  WorldArgs eval_world;
  std::string eval_policy = "orca";
  std::string eval_phase = "test";
  std::uint32_t eval_cases = 500;
  std::uint32_t eval_first = 0;
  std::string eval_json;
  bool eval_quiet = false;
  double eval_gamma = 0.9;
  eval->add_option("--policy", eval_policy, "robot policy: orca")->check(CLI::IsMember({"orca"}))->capture_default_str();
  add_world_options(eval, eval_world);
  eval->add_option("--phase", eval_phase, "case set: test (seeds 1000+i, 500 cases), val (seeds i, 100), train (2000+i)")
      ->check(CLI::IsMember({"test", "val", "train"}))
      ->capture_default_str();
  eval->add_option("--cases", eval_cases, "number of cases to run")->check(CLI::Range(1u, 1000000u))->capture_default_str();
  eval->add_option("--first", eval_first, "index of the first case")->capture_default_str();
  eval->add_option("--gamma", eval_gamma, "discount of the cumulative reward")->check(CLI::Range(0.0, 1.0))->capture_default_str();
  eval->add_option("--json", eval_json, "write the summary and per-case records to this JSON file");
  eval->add_flag("--quiet", eval_quiet, "no progress line");

  // sim
  CLI::App* simc = app.add_subcommand("sim", "run one case, write its trajectory (CSV) and a figure (SVG)");
  WorldArgs sim_world;
  std::string sim_policy = "orca";
  std::string sim_phase = "test";
  std::uint32_t sim_case = 0;
  std::string sim_csv, sim_svg;
  simc->add_option("--policy", sim_policy, "robot policy: orca")->check(CLI::IsMember({"orca"}))->capture_default_str();
  add_world_options(simc, sim_world);
  simc->add_option("--phase", sim_phase, "case set: test, val or train")
      ->check(CLI::IsMember({"test", "val", "train"}))
      ->capture_default_str();
  simc->add_option("--case", sim_case, "case index within the phase")->required();
  simc->add_option("--trajectory", sim_csv, "write per-step positions and velocities to this CSV file");
  simc->add_option("--figure", sim_svg, "draw the episode (circles with time stamps, robot in yellow) to this SVG file");

  // CLI11 would only say "A subcommand is required" for a mistyped one.
  std::string names;
  bool known = false;
  for (const CLI::App* sub : app.get_subcommands({})) {
    names += (names.empty() ? "" : ", ") + sub->get_name();
    known = known || (argc > 1 && sub->get_name() == argv[1]);
  }
  if (argc > 1 && argv[1][0] != '-' && !known) {
    std::fprintf(stderr, "dsarl: error: unknown command '%s' (allowed: %s)\nRun 'dsarl --help' for usage.\n", argv[1],
                 names.c_str());
    return kExitUsage;
  }

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "dsarl: error: %s\nRun 'dsarl %s--help' for the allowed options.\n", e.what(),
                 app.get_subcommands().empty() ? "" : (app.get_subcommands().front()->get_name() + " ").c_str());
    return kExitUsage;
  }

  try {
    if (eval->parsed()) {
      dsarl::tools::EvalOptions o;
      o.policy = eval_policy;
      o.phase = dsarl::tools::parse_phase(eval_phase);
      o.first = eval_first;
      o.count = eval_cases;
      o.gamma = eval_gamma;
      o.progress = !eval_quiet;
      dsarl::tools::validate_case_range(o.phase, o.first, o.count);
      const dsarl::sim::WorldConfig config = build_world(eval_world, eval);
      const dsarl::tools::EvalReport report = dsarl::tools::run_eval(config, o);
      std::printf("%s setting, %s reward, %s cases %u..%u (%u), %.2f s wall\n",
                  config.robot_visible ? "visible" : "invisible", dsarl::tools::to_string(config.reward.kind),
                  dsarl::sim::to_string(o.phase), o.first, o.first + o.count - 1, o.count, report.wall_seconds);
      std::printf("%s\n%s\n", dsarl::tools::table_header().c_str(),
                  dsarl::tools::table_row(method_name(report.policy), report.summary).c_str());
      if (!eval_json.empty()) {
        write_json_file(eval_json, dsarl::tools::to_json(report));
        std::printf("wrote %s\n", eval_json.c_str());
      }
      return 0;
    }
    if (simc->parsed()) {
      const dsarl::sim::Phase phase = dsarl::tools::parse_phase(sim_phase);
      dsarl::tools::validate_case_range(phase, sim_case, 1);
      const dsarl::sim::WorldConfig config = build_world(sim_world, simc);
      auto policy = dsarl::tools::make_policy(sim_policy);
      dsarl::sim::CrowdWorld world(config);
      std::vector<dsarl::sim::TrajectoryFrame> frames;
      dsarl::sim::EpisodeOptions eo;
      eo.trajectory = &frames;
      const dsarl::sim::EpisodeRecord rec = dsarl::sim::run_episode(world, *policy, phase, sim_case, eo);
      std::printf("%s case %u (seed %u), %s: %s after %.2f s, reward %.4f, min separation %.3f m\n",
                  dsarl::sim::to_string(phase), rec.index, rec.seed, config.robot_visible ? "visible" : "invisible",
                  dsarl::sim::to_string(rec.outcome), rec.time, rec.reward, rec.min_separation);
      if (!sim_csv.empty()) {
        dsarl::tools::write_trajectory_csv(sim_csv, frames);
        std::printf("wrote %s (%zu steps)\n", sim_csv.c_str(), frames.size());
      }
      if (!sim_svg.empty()) {
        dsarl::tools::FigureOptions fo;
        char title[200];
        std::snprintf(title, sizeof title, "%s, %s case %u, %s robot: %s at %.2f s", method_name(sim_policy).c_str(),
                      dsarl::sim::to_string(phase), rec.index, config.robot_visible ? "visible" : "invisible",
                      dsarl::sim::to_string(rec.outcome), rec.time);
        fo.title = title;
        dsarl::tools::write_trajectory_svg(sim_svg, frames, fo);
        std::printf("wrote %s\n", sim_svg.c_str());
      }
      return 0;
    }
  } catch (const std::invalid_argument& e) {  // bad option value or config (ConfigError included)
    std::fprintf(stderr, "dsarl: error: %s\n", e.what());
    return kExitUsage;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "dsarl: error: %s\n", e.what());
    return kExitFailure;
  }
  return kExitFailure;
}
