#include "firmware_frames_fuzz.hpp"

#include "dsarl/runtime/can/can_protocol.hpp"
#include "dsarl/runtime/firmware/firmware_core.hpp"

namespace dsarl::fuzz {

namespace {

struct Reader {
  const std::uint8_t* p;
  std::size_t n;
  std::uint8_t u8() {
    if (n == 0) return 0;
    --n;
    return *p++;
  }
  std::uint16_t u16() { return static_cast<std::uint16_t>(u8() | (u8() << 8)); }
  bool done() const { return n == 0; }
};

struct KernelProbe {
  int calls = 0;
};

// Always asks for motion, so a command from garbage would show as motion.
void moving_kernel(void* context, const q::Observation&, q::Decision& d) {
  ++static_cast<KernelProbe*>(context)->calls;
  d = {};
  d.status = q::DecisionStatus::kOk;
  d.action = 1;
  d.vx = Q16::from_raw(1 << 16);
}

std::uint64_t zero_clock(void*) { return 0; }

can::Snapshot snapshot_from(Reader& r, std::uint16_t sequence, std::uint16_t timestamp_ms) {
  can::Snapshot s{};
  s.motion = {static_cast<std::int16_t>(r.u16()), static_cast<std::int16_t>(r.u16()),
              static_cast<std::int16_t>(r.u16()), static_cast<std::int16_t>(r.u16())};
  s.goal = {static_cast<std::int16_t>(r.u16()), static_cast<std::int16_t>(r.u16()), static_cast<std::int16_t>(r.u16())};
  s.params = {r.u16(), r.u16()};
  s.human_count = r.u8() % 12;
  for (int i = 0; i < s.human_count; ++i) {
    s.humans[i] = {static_cast<std::int16_t>(r.u16()), static_cast<std::int16_t>(r.u16()),
                   static_cast<std::int16_t>(static_cast<std::int16_t>(r.u16() % 4096) - 2048),
                   static_cast<std::int16_t>(static_cast<std::int16_t>(r.u16() % 4096) - 2048), r.u8()};
  }
  s.sequence = sequence;
  s.timestamp_ms = timestamp_ms;
  return s;
}

}  // namespace

bool run_firmware_on_frames(const std::uint8_t* data, std::size_t size, const char** what, std::size_t* decisions) {
  Reader r{data, size};
  KernelProbe probe;
  struct Count {  // adds the kernel calls to *decisions on every way out
    const KernelProbe& probe;
    std::size_t* decisions;
    ~Count() {
      if (decisions) *decisions += static_cast<std::size_t>(probe.calls);
    }
  } count{probe, decisions};
  fw::FirmwareConfig config;
  config.node = static_cast<std::uint8_t>(r.u8() & 0x0F);
  const fw::DecisionKernel kernel{&moving_kernel, &probe};
  fw::FirmwareCore<> core(config, kernel, {&zero_clock, nullptr});
  std::uint64_t now_us = 0;
  std::uint16_t sequence = static_cast<std::uint16_t>(r.u16());
  can::Frame pending[can::kMaxSnapshotHumans + 4];
  int pending_count = 0;

  auto fail = [&](const char* why) {
    *what = why;
    return false;
  };
  // What came out of one call; `accepted` says whether that call's frame
  // committed an accepted snapshot (the only licence to decide and move).
  auto check_out = [&](const fw::Outbox& out, bool accepted, std::uint16_t echo_of) {
    for (int i = 0; i < out.count; ++i) {
      const can::Frame& f = out.frames[i];
      if (can::node_of(f.id) != config.node) return fail("a frame of another node");
      const auto type = static_cast<can::MessageType>(can::type_of(f.id));
      if (type == can::MessageType::kVelocityCommand) {
        can::VelocityCommand c{};
        if (can::decode_command(f, c) != can::DecodeError::kOk) return fail("the firmware sent an undecodable command");
        const bool motion = c.vx != 0 || c.vy != 0 || c.mode == can::CommandMode::kPolicy;
        if (motion && !accepted) return fail("motion commanded without an accepted snapshot");
        if (motion && c.sequence_echo != static_cast<std::uint8_t>(echo_of & 0xFFU))
          return fail("motion answering another sequence");
      } else if (type == can::MessageType::kFirmwareStatus) {
        can::FirmwareStatus s{};
        if (can::decode_status(f, s) != can::DecodeError::kOk) return fail("the firmware sent a bad status");
      } else if (type == can::MessageType::kRejectCounters) {
        can::RejectCounters rc{};
        if (can::decode_reject_counters(f, rc) != can::DecodeError::kOk)
          return fail("the firmware sent bad reject counters");
      } else {
        return fail("the firmware sent a frame of an unexpected type");
      }
    }
    return true;
  };
  auto feed = [&](const can::Frame& f) {
    // The decoders on every frame, whatever it is: no crash, no UB.
    can::VelocityCommand c{};
    can::FirmwareStatus st{};
    can::RejectCounters rc{};
    (void)can::decode_command(f, c);
    (void)can::decode_status(f, st);
    (void)can::decode_reject_counters(f, rc);
    (void)can::is_valid_reset(f);
    const std::uint32_t accepted_before = core.counters().snapshots_accepted;
    const std::uint32_t deadline_before = core.counters().deadline_misses;
    const int calls_before = probe.calls;
    const bool was_fault = core.state() == can::FirmwareState::kFault;
    fw::Outbox out;
    core.on_frame(f, now_us, out);
    const bool decided = probe.calls != calls_before;
    const bool accepted =
        core.counters().snapshots_accepted != accepted_before || core.counters().deadline_misses != deadline_before;
    if (decided && was_fault) return fail("decided while a fault was latched");
    if (decided && can::type_of(f.id) != static_cast<std::uint8_t>(can::MessageType::kSnapshotCommit)) {
      return fail("decided on a frame that commits no snapshot");
    }
    // The echo a motion command may carry: the committed sequence (commit bytes 0..1).
    const auto echo = static_cast<std::uint16_t>(f.data[0] | (f.data[1] << 8));
    return check_out(out, decided && accepted, echo);
  };

  while (!r.done()) {
    const std::uint8_t op = r.u8();
    now_us += static_cast<std::uint64_t>(r.u8()) * 1000U;
    switch (op % 8) {
      case 0:
      case 1: {  // a raw frame, biased to this node's IDs
        can::Frame f{};
        const std::uint16_t id = r.u16();
        f.id = (id & 0x8000U) ? (id & can::kSffMask)
                              : can::frame_id(static_cast<can::MessageType>((id >> 4) & 0x7FU), config.node);
        if (id & 0x4000U) f.id |= (op & 0x80U) ? can::kEffFlag : can::kRtrFlag;
        f.fd = (op & 0x40U) != 0;
        f.len = static_cast<std::uint8_t>(r.u8() % ((f.fd ? can::kFdMaxLen : can::kClassicMaxLen) + 1));
        for (int i = 0; i < f.len; ++i) f.data[i] = r.u8();
        if (!feed(f)) return false;
        break;
      }
      case 2: {  // a whole valid snapshot, newer or not, classic or FD
        sequence = static_cast<std::uint16_t>(sequence + (r.u8() % 4));
        const can::Snapshot s = snapshot_from(r, sequence, static_cast<std::uint16_t>(now_us / 1000U));
        pending_count = can::encode_snapshot(config.node, s, (op & 0x40U) != 0, pending, can::kMaxSnapshotHumans + 4);
        for (int i = 0; i < pending_count; ++i) {
          if (!feed(pending[i])) return false;
        }
        break;
      }
      case 3: {  // the last snapshot again, one bit flipped, or a frame dropped/repeated
        if (pending_count <= 0) break;
        can::Frame copy[can::kMaxSnapshotHumans + 4];
        for (int i = 0; i < pending_count; ++i) copy[i] = pending[i];
        const int k = r.u8() % pending_count;
        const std::uint8_t how = r.u8();
        if (copy[k].len > 0)
          copy[k].data[how % copy[k].len] =
              static_cast<std::uint8_t>(copy[k].data[how % copy[k].len] ^ (1U << (how % 8)));
        for (int i = 0; i < pending_count; ++i) {
          if ((how & 0x80U) && i == k) continue;  // dropped
          if (!feed(copy[i])) return false;
        }
        break;
      }
      case 4: {  // the period boundary: only zero commands may come out
        fw::Outbox out;
        const int calls_before = probe.calls;
        core.on_period(out);
        if (probe.calls != calls_before) return fail("decided at a period boundary");
        if (!check_out(out, false, 0)) return false;
        break;
      }
      case 5:
        if (!feed(can::encode_reset(config.node))) return false;
        break;
      case 6: {  // an error frame of any class
        can::Frame e{};
        e.id = can::kErrFlag | (static_cast<std::uint32_t>(r.u16()) & 0x1FFU);
        e.len = 8;
        for (int i = 0; i < 8; ++i) e.data[i] = r.u8();
        if (!feed(e)) return false;
        break;
      }
      default: core.on_transport_fault(static_cast<std::uint8_t>(1U << (r.u8() % 4))); break;
    }
  }
  return true;
}

}  // namespace dsarl::fuzz
