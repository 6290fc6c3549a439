// The SocketCAN bus on a real kernel CAN stack (vcan): frames, kernel
// filters, CAN FD, receive timestamps, error frames into the firmware core,
// send failures (a down link, a full transmit queue), and the firmware loop
// answering a snapshot over the socket.
// Needs AF_CAN and a vcan interface (DSARL_VCAN_IFACE, default vcan0): the
// QEMU guest of run_vm_tests.sh has both; elsewhere these tests skip, except
// the one that checks the error a missing CAN stack or interface gives.
#include <sys/time.h>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <fstream>
#include <stdexcept>
#include <string>
#include <thread>

#include <gtest/gtest.h>

#include "dsarl/bus/open_bus.hpp"
#include "dsarl/bus/socketcan_bus.hpp"
#include "dsarl/firmware/firmware_loop.hpp"
#include "dsarl/runtime/firmware/firmware_core.hpp"

namespace {

using namespace dsarl;

std::string iface() {
  const char* e = std::getenv("DSARL_VCAN_IFACE");
  return e ? e : "vcan0";
}

bool have_vcan(std::string* why) {
  if (!sim::socketcan_supported(why)) return false;
  if (!std::ifstream("/sys/class/net/" + iface() + "/mtu")) {
    *why = "no interface " + iface();
    return false;
  }
  return true;
}

#define REQUIRE_VCAN()                                             \
  do {                                                             \
    std::string why;                                               \
    if (!have_vcan(&why)) GTEST_SKIP() << "no vcan here: " << why; \
  } while (0)

constexpr std::int64_t kWaitUs = 2000000;    // generous: the frame is already queued or never comes
constexpr std::int64_t kNothingUs = 100000;  // a frame that was filtered out must not arrive in this time either

double realtime_now() {
  timeval tv{};
  gettimeofday(&tv, nullptr);
  return static_cast<double>(tv.tv_sec) + 1e-6 * static_cast<double>(tv.tv_usec);
}

can::Frame frame(std::uint32_t id, std::uint8_t len, std::uint8_t seed, bool fd = false) {
  can::Frame f;
  f.id = id;
  f.len = len;
  f.fd = fd;
  for (int i = 0; i < len; ++i) f.data[i] = static_cast<std::uint8_t>(seed + 7 * i);
  return f;
}

void expect_same(const can::Frame& a, const can::Frame& b) {
  EXPECT_EQ(a.id, b.id);
  EXPECT_EQ(a.len, b.len);
  EXPECT_EQ(a.fd, b.fd);
  for (int i = 0; i < a.len && i < b.len; ++i) EXPECT_EQ(a.data[i], b.data[i]) << "byte " << i;
}

TEST(SocketCanBus, MissingInterfaceOrStackIsNamedWithTheFix) {
  try {
    (void)sim::open_bus("socketcan:dsarlnone7");
    FAIL() << "opened a bus on an interface that does not exist";
  } catch (const std::runtime_error& e) {
    const std::string m = e.what();
    std::string why;
    if (sim::socketcan_supported(&why)) {
      EXPECT_NE(m.find("CAN interface dsarlnone7 not found"), std::string::npos) << m;
      EXPECT_NE(m.find("ip link add dev dsarlnone7 type vcan && ip link set up dsarlnone7"), std::string::npos) << m;
    } else {
      EXPECT_NE(m.find("does this kernel have CAN?"), std::string::npos) << m;
    }
  }
  EXPECT_THROW((void)sim::open_bus("can0"), std::invalid_argument);
}

TEST(SocketCanBus, ClassicFrameRoundTripWithKernelTimestamp) {
  REQUIRE_VCAN();
  auto a = sim::open_socketcan_bus(iface());
  auto b = sim::open_socketcan_bus(iface());
  const double before = realtime_now();
  const can::Frame sent = frame(0x123, 8, 1);
  std::string err;
  ASSERT_TRUE(a->send(sent, &err)) << err;
  const sim::Received r = b->receive(kWaitUs);
  const double after = realtime_now();
  ASSERT_EQ(r.status, sim::ReceiveStatus::kFrame) << r.error;
  expect_same(r.frame, sent);
  // SO_TIMESTAMP: the kernel's receive time, between our send and our read.
  EXPECT_GE(r.timestamp_s, before - 1e-3);
  EXPECT_LE(r.timestamp_s, after + 1e-3);
  // The sender does not hear itself (CAN_RAW's default).
  EXPECT_EQ(a->receive(kNothingUs).status, sim::ReceiveStatus::kTimeout);
  EXPECT_EQ(a->stats().sent, 1u);
  EXPECT_EQ(b->stats().received, 1u);
}

TEST(SocketCanBus, KernelFiltersMatchExactIdsOnly) {
  REQUIRE_VCAN();
  auto a = sim::open_socketcan_bus(iface());
  sim::SocketCanOptions o;
  o.filters = {sim::exact_filter(0x123)};
  auto b = sim::open_socketcan_bus(iface(), o);
  std::string err;
  // Same low 11 bits as an extended ID, a neighbour, a remote frame: none passes.
  ASSERT_TRUE(a->send(frame(can::kEffFlag | 0x123, 8, 2), &err)) << err;
  ASSERT_TRUE(a->send(frame(0x124, 8, 3), &err)) << err;
  ASSERT_TRUE(a->send(frame(can::kRtrFlag | 0x123, 0, 0), &err)) << err;
  ASSERT_TRUE(a->send(frame(0x123, 4, 4), &err)) << err;
  const sim::Received r = b->receive(kWaitUs);
  ASSERT_EQ(r.status, sim::ReceiveStatus::kFrame);
  expect_same(r.frame, frame(0x123, 4, 4));
  EXPECT_EQ(b->receive(kNothingUs).status, sim::ReceiveStatus::kTimeout);
  EXPECT_EQ(b->stats().received, 1u);  // the kernel dropped the others
}

TEST(SocketCanBus, ChangedFiltersAlsoHoldForFramesAlreadyQueued) {
  REQUIRE_VCAN();
  auto a = sim::open_socketcan_bus(iface());
  auto b = sim::open_socketcan_bus(iface());  // everything
  std::string err;
  ASSERT_TRUE(a->send(frame(0x200, 8, 5), &err)) << err;
  // Let it reach b's queue, then narrow b's filters: the kernel would still deliver it.
  ASSERT_TRUE(a->send(frame(0x7FF, 1, 6), &err)) << err;
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  b->set_filters({sim::exact_filter(0x300)}, false);
  ASSERT_TRUE(a->send(frame(0x300, 8, 7), &err)) << err;
  const sim::Received r = b->receive(kWaitUs);
  ASSERT_EQ(r.status, sim::ReceiveStatus::kFrame);
  expect_same(r.frame, frame(0x300, 8, 7));
  EXPECT_EQ(b->stats().filtered_out, 2u);
}

TEST(SocketCanBus, CanFdFramesBetweenFdSocketsOnly) {
  REQUIRE_VCAN();
  sim::SocketCanOptions fd;
  fd.fd = true;
  auto a = sim::open_socketcan_bus(iface(), fd);
  auto b = sim::open_socketcan_bus(iface(), fd);
  auto classic = sim::open_socketcan_bus(iface());
  const can::Frame big = frame(0x131, 64, 9, true);
  std::string err;
  ASSERT_TRUE(a->send(big, &err)) << err;  // vcan's MTU is CANFD_MTU
  const sim::Received r = b->receive(kWaitUs);
  ASSERT_EQ(r.status, sim::ReceiveStatus::kFrame);
  expect_same(r.frame, big);
  // A classic socket never sees FD frames; one sent from it fails, counted.
  EXPECT_EQ(classic->receive(kNothingUs).status, sim::ReceiveStatus::kTimeout);
  EXPECT_FALSE(classic->send(big, &err));
  EXPECT_NE(err.find("without fd"), std::string::npos) << err;
  EXPECT_EQ(classic->stats().send_errors, 1u);
  // Classic frames still reach FD sockets, as classic frames.
  ASSERT_TRUE(classic->send(frame(0x131, 8, 10), &err)) << err;
  const sim::Received c = b->receive(kWaitUs);
  ASSERT_EQ(c.status, sim::ReceiveStatus::kFrame);
  EXPECT_FALSE(c.frame.fd);
}

TEST(SocketCanBus, UserSpaceErrorFrameReachesOnlyErrorFilteredSocketsAndLatchesTheFirmware) {
  REQUIRE_VCAN();
  auto a = sim::open_socketcan_bus(iface());
  sim::SocketCanOptions with_errors;
  with_errors.receive_errors = true;
  with_errors.filters = {sim::exact_filter(0x010)};
  auto listening = sim::open_socketcan_bus(iface(), with_errors);
  auto deaf = sim::open_socketcan_bus(iface());
  can::Frame busoff{};
  busoff.id = can::kErrFlag | can::kErrBusOff;
  busoff.len = 8;
  std::string err;
  ASSERT_TRUE(a->send(busoff, &err)) << err;
  const sim::Received r = listening->receive(kWaitUs);
  ASSERT_EQ(r.status, sim::ReceiveStatus::kFrame);
  EXPECT_EQ(r.frame.id, can::kErrFlag | can::kErrBusOff);
  EXPECT_EQ(deaf->receive(kNothingUs).status, sim::ReceiveStatus::kTimeout);

  const fw::DecisionKernel none{[](void*, const q::Observation&, q::Decision& d) { d = {}; }, nullptr};
  const fw::MicrosecondClock clock{[](void*) -> std::uint64_t { return 0; }, nullptr};
  fw::FirmwareCore<> core({}, none, clock);
  fw::Outbox out;
  core.on_frame(r.frame, 0, out);
  EXPECT_EQ(core.state(), can::FirmwareState::kFault);
  EXPECT_TRUE(core.faults() & can::kFaultBusOff);
}

TEST(SocketCanBus, SendOnADownLinkFailsWithTheReasonAndIsCounted) {
  REQUIRE_VCAN();
  if (std::system("ip link add dev dsarlvcan9 type vcan 2>/dev/null && ip link set up dsarlvcan9") != 0) {
    GTEST_SKIP() << "cannot create a vcan interface here (needs CAP_NET_ADMIN)";
  }
  {
    auto bus = sim::open_socketcan_bus("dsarlvcan9");
    std::string err;
    ASSERT_TRUE(bus->send(frame(0x100, 8, 1), &err)) << err;
    ASSERT_EQ(std::system("ip link set down dsarlvcan9"), 0);
    EXPECT_FALSE(bus->send(frame(0x100, 8, 1), &err));
    EXPECT_NE(err.find("dsarlvcan9: write: "), std::string::npos) << err;
    EXPECT_EQ(bus->stats().send_errors, 1u);
    EXPECT_EQ(bus->stats().sent, 1u);
  }
  (void)std::system("ip link del dsarlvcan9");
}

// A full transmit queue, as a controller that cannot get its frames out has:
// a pfifo qdisc of length 0 makes the kernel drop every frame and return
// ENOBUFS from write(). The bus reports it and counts it; the firmware loop
// counts every status frame it could not send; once the queue drains again
// (qdisc removed) frames go out again.
TEST(SocketCanBus, FullTransmitQueueEnobufsIsReportedAndCounted) {
  REQUIRE_VCAN();
  if (std::system("ip link add dev dsarlvcan8 type vcan 2>/dev/null && ip link set up dsarlvcan8") != 0) {
    GTEST_SKIP() << "cannot create a vcan interface here (needs CAP_NET_ADMIN)";
  }
  struct RemoveInterface {
    ~RemoveInterface() { (void)std::system("ip link del dsarlvcan8"); }
  } remove_interface;
  // iproute2's tc by its path: busybox's shell runs its own (smaller) tc applet first.
  const std::string tc = std::ifstream("/usr/sbin/tc") ? "/usr/sbin/tc" : "tc";
  ASSERT_EQ(std::system((tc + " qdisc add dev dsarlvcan8 root pfifo limit 0").c_str()), 0)
      << "tc (iproute2) must be installed to fill the transmit queue";
  auto bus = sim::open_socketcan_bus("dsarlvcan8");
  std::string err;
  EXPECT_FALSE(bus->send(frame(0x100, 8, 1), &err));
  EXPECT_NE(err.find("dsarlvcan8: write: No buffer space available"), std::string::npos) << err;
  EXPECT_EQ(bus->stats().send_errors, 1u);
  EXPECT_EQ(bus->stats().sent, 0u);

  // The firmware loop's periodic status frames meet the same full queue.
  const fw::DecisionKernel never{[](void*, const q::Observation&, q::Decision& d) { d = {}; }, nullptr};
  const fw::MicrosecondClock clock{[](void*) -> std::uint64_t { return 0; }, nullptr};
  fw::FirmwareConfig config;
  config.node = 8;
  fw::FirmwareCore<> core(config, never, clock);
  std::atomic<bool> stop{false};
  sim::FirmwareLoopOptions lo;
  lo.period_s = 0.02;
  sim::FirmwareLoopReport report;
  std::thread loop([&] { report = sim::run_firmware_loop(*bus, core, lo, stop); });
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  stop.store(true);
  loop.join();
  EXPECT_GE(report.periods, 3u);
  EXPECT_EQ(report.send_failures, 2 * report.periods)
      << "each period sends a status and a reject-counter frame; none went out";
  EXPECT_NE(report.last_error.find("No buffer space available"), std::string::npos) << report.last_error;
  EXPECT_TRUE(core.faults() & can::kFaultTxFailure) << "the status frame's fault bits say transmission failed";
  EXPECT_EQ(bus->stats().sent, 0u);
  EXPECT_EQ(bus->stats().send_errors, 1u + report.send_failures);

  ASSERT_EQ(std::system((tc + " qdisc del dev dsarlvcan8 root").c_str()), 0);
  EXPECT_TRUE(bus->send(frame(0x100, 8, 2), &err)) << err;
  EXPECT_EQ(bus->stats().sent, 1u);
}

// The firmware loop on a socket: a snapshot in, its answer out; a bus-off
// frame latches the fault (fault commands, no answers) until a Reset.
TEST(SocketCanBus, FirmwareLoopAnswersSnapshotsAndLatchesBusOffUntilReset) {
  REQUIRE_VCAN();
  constexpr std::uint8_t kNode = 9;
  sim::SocketCanOptions fw_options;
  fw_options.filters = sim::firmware_receive_filters(kNode);
  fw_options.receive_errors = true;
  auto firmware_bus = sim::open_socketcan_bus(iface(), fw_options);
  sim::SocketCanOptions plant_options;
  plant_options.filters = {sim::exact_filter(can::frame_id(can::MessageType::kVelocityCommand, kNode))};
  auto plant = sim::open_socketcan_bus(iface(), plant_options);

  const fw::DecisionKernel half_ms{[](void*, const q::Observation&, q::Decision& d) {
                                     d = {};
                                     d.status = q::DecisionStatus::kOk;
                                     d.action = 7;
                                     d.vx = Q16::from_raw(1 << 15);  // 0.5 m/s
                                   },
                                   nullptr};
  const fw::MicrosecondClock clock{[](void*) -> std::uint64_t { return 0; }, nullptr};
  fw::FirmwareConfig config;
  config.node = kNode;
  fw::FirmwareCore<> core(config, half_ms, clock);
  std::atomic<bool> stop{false};
  sim::FirmwareLoopOptions lo;
  lo.period_s = 0.05;
  sim::FirmwareLoopReport report;
  std::thread loop([&] { report = sim::run_firmware_loop(*firmware_bus, core, lo, stop); });

  auto send_snapshot = [&](std::uint16_t sequence) {
    can::Snapshot s{};
    s.motion = {0, -4000, 0, 0};
    s.goal = {0, 4000, 15708};
    s.params = {300, 1000};
    s.human_count = 0;
    s.sequence = sequence;
    s.timestamp_ms = 0;
    can::Frame frames[8];
    const int n = can::encode_snapshot(kNode, s, false, frames, 8);
    std::string err;
    for (int i = 0; i < n; ++i) ASSERT_TRUE(plant->send(frames[i], &err)) << err;
  };
  // The next command: the answer (policy, echoing sequence) or a periodic stop.
  auto next_command = [&]() {
    can::VelocityCommand c{};
    const sim::Received r = plant->receive(kWaitUs);
    EXPECT_EQ(r.status, sim::ReceiveStatus::kFrame);
    EXPECT_EQ(can::decode_command(r.frame, c), can::DecodeError::kOk);
    return c;
  };

  send_snapshot(1);
  can::VelocityCommand c = next_command();
  EXPECT_EQ(c.mode, can::CommandMode::kPolicy);
  EXPECT_EQ(c.sequence_echo, 1);
  EXPECT_EQ(c.vx, 500);
  EXPECT_EQ(c.action, 7);

  can::Frame busoff{};
  busoff.id = can::kErrFlag | can::kErrBusOff;
  busoff.len = 8;
  std::string err;
  ASSERT_TRUE(plant->send(busoff, &err)) << err;
  c = next_command();  // the next period's fault command
  EXPECT_EQ(c.mode, can::CommandMode::kFault);
  EXPECT_EQ(c.vx, 0);
  send_snapshot(2);  // not answered while latched: only fault commands follow
  c = next_command();
  EXPECT_EQ(c.mode, can::CommandMode::kFault);

  ASSERT_TRUE(plant->send(can::encode_reset(kNode), &err)) << err;
  send_snapshot(3);
  for (int i = 0; i < 5; ++i) {  // fault commands queued before the reset, then the answer
    c = next_command();
    if (c.mode != can::CommandMode::kFault) break;
  }
  EXPECT_EQ(c.mode, can::CommandMode::kPolicy);
  EXPECT_EQ(c.sequence_echo, 3);

  stop.store(true);
  loop.join();
  EXPECT_EQ(report.send_failures, 0u);
  EXPECT_EQ(report.receive_errors, 0u);
  EXPECT_EQ(core.counters().error_frames, 1u);
  EXPECT_EQ(core.counters().resets, 1u);
  EXPECT_EQ(core.counters().snapshots_accepted, 2u);
}

}  // namespace
