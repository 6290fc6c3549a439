// Host tool: writes what a target image bundles and what its QEMU run must
// print.
//   dsarl_target_inputs <model> <weights.json> <count> <first case> <out dir> <kernel>...
// writes <out dir>/observations_<model>.cpp (the recorded scenes as the CAN
// frames of the snapshots the plant sends, two observations for the
// benchmark, 5 and 16 humans, and the 16-human one's scene as one snapshot's
// frames for the footprint images) and, per kernel named (built into this tool,
// e.g. dsarl_q16_h16), <out dir>/expected_<kernel>.txt: the lines of the
// firmware core fed those frames on the host build of that kernel
// (firmware_run.hpp).
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "dsarl/codegen/recorded_observations.hpp"
#include "dsarl/plant/plant.hpp"
#include "dsarl_q16_h16.hpp"
#include "dsarl_q8w16_h16.hpp"
#include "dsarl_student_q16_h16.hpp"
#include "firmware_run.hpp"
#include "sarl_q16_h16.hpp"
#include "sarl_q8w16_h16.hpp"

namespace {

using Decide = std::function<void(const dsarl::q::Observation&, dsarl::q::Decision&)>;

const std::map<std::string, Decide>& kernels() {
  static const std::map<std::string, Decide> k = {
      {"dsarl_q16_h16", dsarl_generated::dsarl_q16_h16::decide},
      {"dsarl_q8w16_h16", dsarl_generated::dsarl_q8w16_h16::decide},
      {"dsarl_student_q16_h16", dsarl_generated::dsarl_student_q16_h16::decide},
      {"sarl_q16_h16", dsarl_generated::sarl_q16_h16::decide},
      {"sarl_q8w16_h16", dsarl_generated::sarl_q8w16_h16::decide},
  };
  return k;
}

// The benchmark's observations: the first recorded one with 5 humans, and
// the same scene grown to 16 humans by shifted copies of its humans.
std::vector<dsarl::q::Observation> bench_observations(const std::vector<dsarl::q::Observation>& recorded) {
  for (const auto& o : recorded) {
    if (o.human_count != 5) continue;
    dsarl::q::Observation crowd = o;
    for (int k = 0; crowd.human_count < 16; ++k) {
      dsarl::q::ObservedHuman h = o.humans[k % 5];
      h.px = h.px + dsarl::Q16(0.37 * (k + 1));
      crowd.humans[crowd.human_count++] = h;
    }
    return {o, crowd};
  }
  return {};
}

// The recorded scenes as the plant sends them (sim::snapshot_from_world,
// classic frames, node 0): sequence 1, 2, ... and one snapshot a 250 ms
// period, each received 3 ms after its timestamp, so every one is fresh and
// in order. Packed as observation_bundle.hpp's snapshots.
std::vector<std::int32_t> snapshot_words(const std::vector<dsarl::codegen::RecordedScene>& scenes) {
  std::vector<std::int32_t> words;
  for (std::size_t i = 0; i < scenes.size(); ++i) {
    const auto timestamp_ms = static_cast<std::uint16_t>(250 * i);
    const dsarl::can::Snapshot snap = dsarl::sim::snapshot_from_world(scenes[i].robot, scenes[i].humans,
                                                                      static_cast<std::uint16_t>(i + 1), timestamp_ms);
    dsarl::can::Frame frames[dsarl_target::SnapshotFrames::kCapacity];
    const int n = dsarl::can::encode_snapshot(0, snap, false, frames, dsarl_target::SnapshotFrames::kCapacity);
    if (n < 0) {
      std::fprintf(stderr, "dsarl_target_inputs: scene %zu does not fit a snapshot bundle\n", i);
      std::exit(1);
    }
    dsarl_target::pack_snapshot(static_cast<std::uint32_t>(250 * i + 3), frames, n,
                                [&](std::int32_t w) { words.push_back(w); });
  }
  return words;
}

// The footprint images' snapshot: the benchmark's 16-human scene (the first
// recorded scene with 5 humans, grown by the same shifted copies as
// bench_observations, in world units) as the plant sends it: one snapshot,
// sequence 1, timestamp 0, received at 3 ms. Empty if no scene has 5 humans.
std::vector<std::int32_t> bench_snapshot_words(const std::vector<dsarl::codegen::RecordedScene>& scenes) {
  for (const auto& scene : scenes) {
    if (scene.humans.size() != 5) continue;
    dsarl::codegen::RecordedScene crowd = scene;
    for (int k = 0; crowd.humans.size() < 16; ++k) {
      dsarl::sim::ObservableState h = scene.humans[static_cast<std::size_t>(k % 5)];
      h.px += 0.37 * (k + 1);
      crowd.humans.push_back(h);
    }
    return snapshot_words({crowd});
  }
  return {};
}

std::vector<std::int32_t> observation_words(const std::vector<dsarl::q::Observation>& obs) {
  std::vector<std::int32_t> words;
  for (const auto& o : obs) dsarl_target::pack_observation(o, [&](std::int32_t w) { words.push_back(w); });
  return words;
}

std::string bundle_array(const std::string& name, const std::vector<std::int32_t>& words) {
  std::ostringstream s;
  s << "const std::int32_t " << name << "Words[" << words.size() << "] = {";
  for (std::size_t i = 0; i < words.size(); ++i) s << (i % 10 == 0 ? "\n    " : " ") << words[i] << ",";
  s << "};\n";
  return s.str();
}

bool write_file(const std::string& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary);
  f << text;
  f.close();
  if (!f) std::fprintf(stderr, "dsarl_target_inputs: cannot write %s\n", path.c_str());
  return static_cast<bool>(f);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 7) {
    std::fprintf(stderr, "usage: %s <model> <weights.json> <count> <first case> <out dir> <kernel>...\n", argv[0]);
    return 2;
  }
  const std::string model = argv[1], weights = argv[2], dir = argv[5];
  const auto count = static_cast<std::size_t>(std::strtoul(argv[3], nullptr, 10));
  const auto first_case = static_cast<std::uint32_t>(std::strtoul(argv[4], nullptr, 10));
  const std::vector<dsarl::codegen::RecordedScene> scenes = dsarl::codegen::recorded_scenes(weights, count, first_case);
  const std::vector<dsarl::q::Observation> recorded = dsarl::codegen::recorded_observations(scenes);
  const std::vector<dsarl::q::Observation> bench = bench_observations(recorded);
  const std::vector<std::int32_t> snapshots = snapshot_words(scenes);
  const std::vector<std::int32_t> bench_snapshot = bench_snapshot_words(scenes);
  if (bench.size() != 2 || bench_snapshot.empty()) {
    std::fprintf(stderr, "dsarl_target_inputs: no recorded observation with 5 humans\n");
    return 1;
  }

  std::ostringstream src;
  src << "// Generated by dsarl_target_inputs from " << weights << ": the CAN frames of " << scenes.size()
      << " snapshots of scenes recorded from test cases " << first_case << ".. (codegen::recorded_scenes,\n"
      << "// sim::snapshot_from_world, can::encode_snapshot), and the benchmark's two observations (5 and 16 humans),\n"
      << "// and the 16-human one's scene as the CAN frames of one snapshot (the footprint images).\n"
      << "// Packing: observation_bundle.hpp.\n"
      << "#include \"observation_bundle.hpp\"\n\nnamespace dsarl_target {\nnamespace {\n"
      << bundle_array("kSnapshot", snapshots) << bundle_array("kBench", observation_words(bench))
      << bundle_array("kBenchSnapshot", bench_snapshot) << "}  // namespace\n\n"
      << "extern const ObservationBundle kRecordedSnapshots;\nextern const ObservationBundle kBenchObservations;\n"
      << "extern const ObservationBundle kBenchSnapshot;\n"
      << "const ObservationBundle kRecordedSnapshots = {kSnapshotWords, sizeof kSnapshotWords / 4, " << scenes.size()
      << "};\n"
      << "const ObservationBundle kBenchObservations = {kBenchWords, sizeof kBenchWords / 4, 2};\n"
      << "const ObservationBundle kBenchSnapshot = {kBenchSnapshotWords, sizeof kBenchSnapshotWords / 4, 1};\n\n"
      << "}  // namespace dsarl_target\n";
  if (!write_file(dir + "/observations_" + model + ".cpp", src.str())) return 1;

  for (int a = 6; a < argc; ++a) {
    const auto it = kernels().find(argv[a]);
    if (it == kernels().end()) {
      std::fprintf(stderr, "dsarl_target_inputs: unknown kernel %s\n", argv[a]);
      return 2;
    }
    // The host build of the core: the same frames, a clock that stays at 0
    // (firmware_run.hpp says why the clocks cannot change what is compared).
    const dsarl::fw::DecisionKernel kernel{
        [](void* k, const dsarl::q::Observation& o, dsarl::q::Decision& d) { (*static_cast<const Decide*>(k))(o, d); },
        const_cast<Decide*>(&it->second)};
    const dsarl::fw::MicrosecondClock clock{[](void*) -> std::uint64_t { return 0; }, nullptr};
    dsarl_target::TestFirmware core(dsarl_target::test_firmware_config(), kernel, clock);
    std::string lines;
    dsarl_target::LineBuffer line;
    dsarl_target::SnapshotFrames s;
    dsarl::fw::Outbox out;
    std::size_t offset = 0;
    for (std::size_t i = 0; i < scenes.size(); ++i) {
      const int used =
          dsarl_target::unpack_snapshot(snapshots.data() + offset, static_cast<int>(snapshots.size() - offset), s);
      if (used == 0) {
        std::fprintf(stderr, "dsarl_target_inputs: snapshot %zu does not unpack\n", i);
        return 1;
      }
      offset += static_cast<std::size_t>(used);
      dsarl_target::feed_snapshot(core, s, out);
      // Every recorded snapshot is fresh, in order and valid: each must be
      // answered by exactly one policy or idle command.
      if (out.count != 1) {
        std::fprintf(stderr, "dsarl_target_inputs: snapshot %zu got %d frames from the firmware core, not 1\n", i,
                     out.count);
        return 1;
      }
      dsarl_target::format_command(static_cast<int>(i), out, line);
      lines += line.c_str();
      dsarl_target::format_decision(static_cast<int>(i), core.last_decision(), line);
      lines += line.c_str();
    }
    if (core.counters().rejected != 0) {
      std::fprintf(stderr, "dsarl_target_inputs: the firmware core rejected %u snapshots\n", core.counters().rejected);
      return 1;
    }
    dsarl_target::format_firmware(core, line);
    lines += line.c_str();
    if (!write_file(dir + "/expected_" + it->first + ".txt", lines)) return 1;
  }
  return 0;
}
