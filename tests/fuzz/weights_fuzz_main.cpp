// libFuzzer entry on the weights-file loader (the one parser, parse_model):
// any input either loads or fails with a ModelError naming its origin; any
// other exception escapes and is a finding, as are crashes, leaks and UB.
// A model that loads is valid, so it must save and load back.
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "dsarl/model/model.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using dsarl::model::ModelError;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    const dsarl::model::Model m = dsarl::model::parse_model(text, "fuzz");
    const std::string saved = dsarl::model::to_json(m).dump();
    const dsarl::model::Model back = dsarl::model::parse_model(saved, "fuzz round trip");
    if (back.tensors.size() != m.tensors.size()) {
      std::fprintf(stderr, "a loaded model did not load back the same\n");
      std::abort();
    }
  } catch (const ModelError& e) {
    if (std::string_view(e.what()).rfind("fuzz: ", 0) != 0) {
      std::fprintf(stderr, "a ModelError that does not name its origin: %s\n", e.what());
      std::abort();
    }
  }
  return 0;
}
