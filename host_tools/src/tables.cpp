#include "dsarl/tools/tables.hpp"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

#include <nlohmann/json.hpp>

#include "dsarl/model/model.hpp"
#include "dsarl/tools/env_config.hpp"
#include "dsarl/tools/eval.hpp"

namespace dsarl::tools {

namespace {

struct PaperRow {
  const char* method;
  double success, collision, time, reward;
};

// DSARL paper, Table 1 (invisible) and Table 2 (visible).
const PaperRow kPaperInvisible[] = {{"ORCA", 0.43, 0.57, 10.86, 0.0483},   {"CADRL", 0.87, 0.12, 11.14, 0.2511},
                                    {"LSTM-RL", 0.97, 0.02, 11.92, 0.2820}, {"SARL", 0.99, 0.01, 10.49, 0.3351},
                                    {"DSARL", 1.00, 0.00, 10.39, 0.3439}};
const PaperRow kPaperVisible[] = {{"ORCA", 1.00, 0.00, 12.19, 0.2552},   {"CADRL", 0.92, 0.08, 10.76, 0.2734},
                                  {"LSTM-RL", 0.93, 0.07, 10.42, 0.2854}, {"SARL", 0.99, 0.01, 10.34, 0.3493},
                                  {"DSARL", 1.00, 0.00, 10.24, 0.3505}};

struct Method {
  const char* file;
  const char* name;
};
const Method kMethods[] = {{"cadrl", "CADRL"}, {"lstm_rl", "LSTM-RL"}, {"sarl", "SARL"}, {"dsarl", "DSARL"}};

std::string fmt(const char* f, double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

const PaperRow* paper_row(bool visible, const std::string& method) {
  const PaperRow* rows = visible ? kPaperVisible : kPaperInvisible;
  for (int i = 0; i < 5; ++i) {
    if (method == rows[i].method) return &rows[i];
  }
  return nullptr;
}

void write_card(const std::string& weights, const model::Model& m, const std::vector<std::string>& rows) {
  const std::string card = weights.substr(0, weights.size() - 5) + ".md";
  std::ostringstream out;
  out << "# Model card: " << std::filesystem::path(weights).filename().string() << "\n\n";
  out << "- Policy: " << model::to_string(m.arch.kind) << ", input " << m.arch.input_dim() << ", "
      << m.actions.count() << " actions, lookahead " << model::to_string(m.lookahead) << ", gamma " << m.gamma << "\n";
  out << "- Trained in: " << (m.env.robot_visible ? "visible" : "invisible") << " setting, reward function "
      << to_string(m.env.reward.kind) << ", " << m.env.human_num << " humans, " << sim::to_string(m.env.train_val_scenario) << "\n";
  out << "- Source: " << m.provenance.source << " (" << m.provenance.trainer_version << "), seed " << m.provenance.seed
      << ", created " << m.provenance.created << ", wall time " << fmt("%.0f", m.provenance.wall_seconds) << " s\n";
  out << "- Schedule: `" << m.provenance.schedule << "`\n";
  out << "- Training notes: `" << m.provenance.notes << "`\n\n";
  out << "## Evaluation (500 test cases, `dsarl tables`)\n\n";
  out << "| Method | lookahead | Success | Collision | Time (s) | Reward (CrowdNav) | Reward (eq. 2) | Discomfort |\n|---|---|---|---|---|---|---|---|\n";
  for (const std::string& r : rows) out << r << "\n";
  std::ofstream(card) << out.str();
  std::printf("wrote %s\n", card.c_str());
}

}  // namespace

std::string make_tables(const TablesOptions& o) {
  std::ostringstream md;
  for (const bool visible : {false, true}) {
    md << "### Table " << (visible ? "2 (visible)" : "1 (invisible)") << ", " << o.cases << " test cases\n\n";
    md << "| Method | lookahead | Success | Collision | Time (s) | Reward (CrowdNav) | Reward (eq. 2) | Discomfort | paper: Success | Collision | Time (s) | Reward |\n";
    md << "|---|---|---|---|---|---|---|---|---|---|---|---|\n";
    std::printf("\n%s setting (%u test cases)\n%-16s %-8s %8s %9s %8s %9s %9s %10s | %8s %9s %8s %8s\n",
                visible ? "Visible (Table 2)" : "Invisible (Table 1)", o.cases, "Method", "look", "Success",
                "Collision", "Time(s)", "Reward", "Rwd(eq2)", "Discomfort", "paper:S", "C", "Time", "Reward");
    auto row = [&](const std::string& method, const std::string& lookahead, const sim::RunSummary& s) {
      const PaperRow* p = paper_row(visible, method);
      std::printf("%-16s %-8s %8.3f %9.3f %8.2f %9.4f %9.4f %10.4f | ", method.c_str(), lookahead.c_str(), s.success,
                  s.collision, s.nav_time, s.reward_crowdnav, s.reward_paper, s.discomfort_frequency);
      if (p != nullptr) {
        std::printf("%8.2f %9.2f %8.2f %8.4f\n", p->success, p->collision, p->time, p->reward);
      } else {
        std::printf("\n");
      }
      std::string line = "| " + method + " | " + lookahead + " | " + fmt("%.3f", s.success) + " | " + fmt("%.3f", s.collision) +
                         " | " + fmt("%.2f", s.nav_time) + " | " + fmt("%.4f", s.reward_crowdnav) + " | " +
                         fmt("%.4f", s.reward_paper) + " | " + fmt("%.4f", s.discomfort_frequency) + " | ";
      line += p ? fmt("%.2f", p->success) + " | " + fmt("%.2f", p->collision) + " | " + fmt("%.2f", p->time) + " | " +
                      fmt("%.4f", p->reward) + " |"
                : " | | | |";
      md << line << "\n";
      return line;
    };
    EvalOptions eo;
    eo.count = o.cases;
    eo.progress = o.progress;
    sim::WorldConfig orca_world;
    orca_world.robot_visible = visible;
    eo.policy = "orca";
    row("ORCA", "-", run_eval(orca_world, eo).summary);
    for (const Method& m : kMethods) {
      const std::string path = o.weights_dir + "/" + m.file + (visible ? "_visible.json" : "_invisible.json");
      if (!std::filesystem::exists(path)) {
        std::printf("%-16s (no %s yet)\n", m.name, path.c_str());
        md << "| " << m.name << " | | not trained yet (`" << path << "`) | | | | | | | | | |\n";
        continue;
      }
      const model::Model model = model::load_model(path);
      std::vector<std::string> card_rows;
      eo.policy = path;
      eo.lookahead = "";
      card_rows.push_back(row(m.name, model::to_string(model.lookahead) == std::string("oracle") ? "oracle" : "CV",
                              run_eval(model.env, eo).summary));
      const bool attention = model.arch.kind == model::PolicyKind::kSarl || model.arch.kind == model::PolicyKind::kDsarl;
      if (o.oracle_rows && attention && model.lookahead != model::LookaheadMode::kOracle) {
        eo.lookahead = "oracle";
        card_rows.push_back(row(m.name, "oracle", run_eval(model.env, eo).summary));
      }
      if (o.write_cards) write_card(path, model, card_rows);
    }
    md << "\n";
  }
  md << "CV: constant-velocity lookahead (what a board runs); oracle: the true ORCA step (CrowdNav's query_env). "
        "Reward (CrowdNav) is CrowdNav's env.config reward; Reward (eq. 2) the DSARL paper's; each learned model acts "
        "with the reward function it was trained with.\n";
  if (!o.markdown_out.empty()) {
    std::ofstream(o.markdown_out) << md.str();
    std::printf("wrote %s\n", o.markdown_out.c_str());
  }
  return md.str();
}

}  // namespace dsarl::tools
