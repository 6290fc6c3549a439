#include "dsarl/bus/socketcan_bus.hpp"

#include <fcntl.h>
#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <mutex>
#include <stdexcept>

namespace dsarl::sim {

// Our frame flags are Linux's, so IDs pass through unchanged.
static_assert(can::kEffFlag == CAN_EFF_FLAG && can::kRtrFlag == CAN_RTR_FLAG && can::kErrFlag == CAN_ERR_FLAG);
static_assert(can::kSffMask == CAN_SFF_MASK && can::kErrBusOff == CAN_ERR_BUSOFF && can::kErrCrtl == CAN_ERR_CRTL);
static_assert(can::kFdMaxLen == CANFD_MAX_DLEN && can::kClassicMaxLen == CAN_MAX_DLEN);

namespace {

std::string errno_text(const std::string& what) { return what + ": " + std::strerror(errno); }

class SocketCanBus final : public Bus {
 public:
  SocketCanBus(const std::string& name, const SocketCanOptions& o) : name_(name), options_(o) {
    fd_ = ::socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
    if (fd_ < 0)
      throw std::runtime_error(
          errno_text("socket(PF_CAN, SOCK_RAW, CAN_RAW) for " + name + " (does this kernel have CAN?)"));
    try {
      open(o);
    } catch (...) {
      ::close(fd_);
      throw;
    }
  }
  ~SocketCanBus() override { ::close(fd_); }
  SocketCanBus(const SocketCanBus&) = delete;
  SocketCanBus& operator=(const SocketCanBus&) = delete;

  void set_filters(const std::vector<BusFilter>& filters, bool receive_errors) override {
    apply_filters(filters, receive_errors);
    std::lock_guard<std::mutex> lock(mutex_);
    filters_ = filters;
    receive_errors_ = receive_errors;
  }

  bool send(const can::Frame& f, std::string* error) override {
    auto fail = [&](const std::string& why) {
      std::lock_guard<std::mutex> lock(mutex_);
      ++stats_.send_errors;
      if (error) *error = name_ + ": " + why;
      return false;
    };
    if (f.len > (f.fd ? can::kFdMaxLen : can::kClassicMaxLen)) {
      return fail("frame length " + std::to_string(f.len) + " is too long for a " + (f.fd ? "CAN FD" : "classic CAN") +
                  " frame");
    }
    if (f.fd && !fd_enabled_) {
      return fail(options_.fd ? "the device MTU is " + std::to_string(mtu_) + ", not CANFD_MTU (72): no CAN FD frames"
                              : "a CAN FD frame on a bus opened without fd");
    }
    canfd_frame out{};
    out.can_id = f.id;
    out.len = f.len;
    std::memcpy(out.data, f.data, f.len);
    const std::size_t size = f.fd ? CANFD_MTU : CAN_MTU;
    // Full queue (ENOBUFS on real controllers, EAGAIN on a non-blocking
    // socket): wait briefly for room, then report instead of blocking the loop.
    for (int attempt = 0; attempt < 2; ++attempt) {
      const ssize_t n = ::write(fd_, &out, size);
      if (n == static_cast<ssize_t>(size)) {
        std::lock_guard<std::mutex> lock(mutex_);
        ++stats_.sent;
        return true;
      }
      if (n >= 0) return fail("short write of " + std::to_string(n) + " bytes");
      if ((errno != ENOBUFS && errno != EAGAIN) || attempt == 1) return fail(errno_text("write"));
      pollfd p{fd_, POLLOUT, 0};
      (void)::poll(&p, 1, options_.send_wait_ms);
    }
    return fail("write: no room");
  }

  Received receive(std::int64_t timeout_us) override {
    for (;;) {
      Received r = receive_one(timeout_us);
      if (r.status != ReceiveStatus::kFrame || passes(r.frame)) return r;
      std::lock_guard<std::mutex> lock(mutex_);
      ++stats_.filtered_out;  // queued under an earlier filter: not ours now
      timeout_us = 0;
    }
  }

  BusStats stats() const override {
    std::lock_guard<std::mutex> lock(mutex_);
    return stats_;
  }

 private:
  void open(const SocketCanOptions& o) {
    if (name_.empty() || name_.size() >= IFNAMSIZ)
      throw std::runtime_error("CAN interface name '" + name_ + "' is not a valid interface name");
    ifreq ifr{};
    std::strncpy(ifr.ifr_name, name_.c_str(), IFNAMSIZ - 1);
    if (::ioctl(fd_, SIOCGIFINDEX, &ifr) < 0) {
      throw std::runtime_error("CAN interface " + name_ + " not found (" + std::strerror(errno) +
                               "); create a virtual one with: ip link add dev " + name_ +
                               " type vcan && ip link set up " + name_);
    }
    const int index = ifr.ifr_ifindex;
    if (::ioctl(fd_, SIOCGIFMTU, &ifr) < 0) throw std::runtime_error(errno_text("SIOCGIFMTU on " + name_));
    mtu_ = ifr.ifr_mtu;
    if (o.fd) {
      const int on = 1;
      // FD only where the device carries it; otherwise sends of FD frames fail with the reason.
      if (mtu_ == CANFD_MTU) {
        if (::setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_FD_FRAMES, &on, sizeof on) < 0) {
          throw std::runtime_error(errno_text("CAN_RAW_FD_FRAMES on " + name_));
        }
        fd_enabled_ = true;
      }
    }
    if (o.receive_own) {
      const int on = 1;
      if (::setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_RECV_OWN_MSGS, &on, sizeof on) < 0) {
        throw std::runtime_error(errno_text("CAN_RAW_RECV_OWN_MSGS on " + name_));
      }
    }
    const int on = 1;
    if (::setsockopt(fd_, SOL_SOCKET, SO_TIMESTAMP, &on, sizeof on) < 0)
      throw std::runtime_error(errno_text("SO_TIMESTAMP on " + name_));
    if (::setsockopt(fd_, SOL_SOCKET, SO_RXQ_OVFL, &on, sizeof on) < 0)
      throw std::runtime_error(errno_text("SO_RXQ_OVFL on " + name_));
    if (o.receive_buffer_bytes > 0 &&
        ::setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &o.receive_buffer_bytes, sizeof o.receive_buffer_bytes) < 0) {
      throw std::runtime_error(errno_text("SO_RCVBUF on " + name_));
    }
    // Filters before bind: no frame outside them is ever queued.
    apply_filters(o.filters, o.receive_errors);
    filters_ = o.filters;
    receive_errors_ = o.receive_errors;
    sockaddr_can addr{};
    addr.can_family = AF_CAN;
    addr.can_ifindex = index;
    if (::bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) < 0)
      throw std::runtime_error(errno_text("bind to " + name_));
  }

  void apply_filters(const std::vector<BusFilter>& filters, bool receive_errors) {
    std::vector<can_filter> k;
    for (const BusFilter& f : filters) k.push_back({f.id, f.mask});
    if (k.empty()) k.push_back({0, 0});  // receive everything (an empty list would mean nothing)
    if (::setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_FILTER, k.data(),
                     static_cast<socklen_t>(k.size() * sizeof(can_filter))) < 0) {
      throw std::runtime_error(errno_text("CAN_RAW_FILTER on " + name_));
    }
    const can_err_mask_t errors = receive_errors ? CAN_ERR_MASK : 0;
    if (::setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &errors, sizeof errors) < 0) {
      throw std::runtime_error(errno_text("CAN_RAW_ERR_FILTER on " + name_));
    }
  }

  bool passes(const can::Frame& f) const {
    std::lock_guard<std::mutex> lock(mutex_);
    if (f.id & can::kErrFlag) return receive_errors_;
    if (filters_.empty()) return true;
    return std::any_of(filters_.begin(), filters_.end(), [&](const BusFilter& b) { return b.matches(f.id); });
  }

  Received receive_one(std::int64_t timeout_us) {
    Received r;
    if (timeout_us > 0) {
      pollfd p{fd_, POLLIN, 0};
      timespec ts{static_cast<time_t>(timeout_us / 1000000), static_cast<long>((timeout_us % 1000000) * 1000)};
      const int n = ::ppoll(&p, 1, &ts, nullptr);
      if (n < 0 && errno != EINTR) return error(errno_text("poll"));
      if (n <= 0) return r;  // timeout (or a signal: the caller checks its stop flag)
      if (p.revents & (POLLERR | POLLNVAL)) return error("poll: socket error");
    }
    canfd_frame in{};
    iovec iov{&in, sizeof in};
    alignas(cmsghdr) char control[CMSG_SPACE(sizeof(timeval)) + CMSG_SPACE(sizeof(std::uint32_t))];
    msghdr msg{};
    msg.msg_iov = &iov;
    msg.msg_iovlen = 1;
    msg.msg_control = control;
    msg.msg_controllen = sizeof control;
    const ssize_t n = ::recvmsg(fd_, &msg, MSG_DONTWAIT);
    if (n < 0) {
      if (errno == EAGAIN || errno == EINTR) return r;
      return error(errno_text("recvmsg"));
    }
    if (n != CAN_MTU && n != CANFD_MTU)
      return error("recvmsg: incomplete CAN frame of " + std::to_string(n) + " bytes");
    r.status = ReceiveStatus::kFrame;
    r.frame.id = in.can_id;
    r.frame.fd = n == CANFD_MTU;
    r.frame.len = std::min<std::uint8_t>(in.len, r.frame.fd ? can::kFdMaxLen : can::kClassicMaxLen);
    std::memcpy(r.frame.data, in.data, r.frame.len);
    for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c != nullptr; c = CMSG_NXTHDR(&msg, c)) {
      if (c->cmsg_level != SOL_SOCKET) continue;
      if (c->cmsg_type == SCM_TIMESTAMP) {
        timeval tv{};
        std::memcpy(&tv, CMSG_DATA(c), sizeof tv);
        r.timestamp_s = static_cast<double>(tv.tv_sec) + 1e-6 * static_cast<double>(tv.tv_usec);
      } else if (c->cmsg_type == SO_RXQ_OVFL) {
        std::uint32_t drops = 0;
        std::memcpy(&drops, CMSG_DATA(c), sizeof drops);
        std::lock_guard<std::mutex> lock(mutex_);
        stats_.receive_drops = drops;  // the socket's running total
      }
    }
    std::lock_guard<std::mutex> lock(mutex_);
    ++stats_.received;
    return r;
  }

  static Received error(const std::string& what) {
    Received r;
    r.status = ReceiveStatus::kError;
    r.error = what;
    return r;
  }

  std::string name_;
  SocketCanOptions options_;
  int fd_ = -1;
  int mtu_ = 0;
  bool fd_enabled_ = false;
  mutable std::mutex mutex_;  // guards filters and stats (send and receive may run in different threads)
  std::vector<BusFilter> filters_;
  bool receive_errors_ = false;
  BusStats stats_;
};

}  // namespace

std::unique_ptr<Bus> open_socketcan_bus(const std::string& interface_name, const SocketCanOptions& options) {
  return std::make_unique<SocketCanBus>(interface_name, options);
}

bool socketcan_supported(std::string* why) {
  const int fd = ::socket(PF_CAN, SOCK_RAW | SOCK_CLOEXEC, CAN_RAW);
  if (fd < 0) {
    if (why) *why = errno_text("socket(PF_CAN, SOCK_RAW, CAN_RAW)");
    return false;
  }
  ::close(fd);
  return true;
}

}  // namespace dsarl::sim
