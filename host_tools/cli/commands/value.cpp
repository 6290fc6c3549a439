// dsarl value: V and attention weights for given rows, to check our networks
// against another implementation.
#include <cstdio>
#include <fstream>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "dsarl/model/model.hpp"
#include "dsarl/model/value_net.hpp"
#include "subcommand.hpp"

namespace dsarl::cli {
namespace {

struct ValueArgs {
  std::string weights, input;
};

nlohmann::json read_json_input(const std::string& input) {
  std::ifstream in(input);
  if (!in) throw std::invalid_argument("--input: cannot open " + input);
  try {
    return nlohmann::json::parse(in);
  } catch (const nlohmann::json::parse_error& e) {
    throw std::invalid_argument("--input: " + input + " is not valid JSON (" + e.what() + ")");
  }
}

// The rows of j, batch-major, each checked to hold `dim` numbers; sets `humans`.
std::vector<float> feature_rows(const nlohmann::json& j, int dim, std::size_t& humans) {
  if (!j.is_array() || j.empty())
    throw std::invalid_argument("--input: must be a non-empty array batch x humans x " + std::to_string(dim));
  humans = j[0].is_array() ? j[0].size() : 0;
  if (humans == 0) throw std::invalid_argument("--input: every batch element needs at least one human row");
  std::vector<float> rows;
  for (std::size_t b = 0; b < j.size(); ++b) {
    if (!j[b].is_array() || j[b].size() != humans) {
      throw std::invalid_argument("--input: batch element " + std::to_string(b) + " must have " +
                                  std::to_string(humans) + " human rows");
    }
    for (std::size_t h = 0; h < humans; ++h) {
      const auto& row = j[b][h];
      if (!row.is_array() || row.size() != static_cast<std::size_t>(dim)) {
        throw std::invalid_argument("--input: row [" + std::to_string(b) + "][" + std::to_string(h) + "] must have " +
                                    std::to_string(dim) + " numbers (the model's input_dim)");
      }
      for (const auto& v : row) {
        if (!v.is_number())
          throw std::invalid_argument("--input: row [" + std::to_string(b) + "][" + std::to_string(h) +
                                      "] holds a non-number");
        rows.push_back(v.get<float>());
      }
    }
  }
  return rows;
}

int run(const ValueArgs& a) {
  const model::Model m = model::load_model(a.weights);
  const nlohmann::json j = read_json_input(a.input);
  const int dim = m.arch.input_dim();
  std::size_t humans = 0;
  const std::vector<float> rows = feature_rows(j, dim, humans);
  model::ValueNetwork net(m);
  nlohmann::json out = nlohmann::json::array();
  for (std::size_t b = 0; b < j.size(); ++b) {
    float v = 0.0f;
    model::AttentionWeights att;
    net.values(rows.data() + b * humans * dim, 1, static_cast<int>(humans), &v, &att);
    nlohmann::json e = {{"value", v}};
    if (!att.alpha.empty()) e["alpha"] = att.alpha;
    if (!att.beta.empty()) e["beta"] = att.beta;
    out.push_back(e);
  }
  std::printf("%s\n", out.dump(2).c_str());
  return 0;
}

}  // namespace

Subcommand add_value(CLI::App& dsarl) {
  CLI::App* cmd = dsarl.add_subcommand(
      "value", "print V and attention weights of a model for given feature rows (batch x humans x features, JSON)");
  auto a = std::make_shared<ValueArgs>();
  cmd->add_option("--policy", a->weights, "weights file")->required();
  cmd->add_option("--input", a->input, "JSON array [batch][humans][input_dim] of joint-state rows")->required();
  return {cmd, [a] { return run(*a); }};
}

}  // namespace dsarl::cli
