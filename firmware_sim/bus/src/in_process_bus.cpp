#include <algorithm>
#include <chrono>
#include <ctime>

#include "dsarl/bus/bus.hpp"

namespace dsarl::sim {

struct InProcessBusHub::Queue {
  std::condition_variable ready;
  std::deque<Received> frames;
  std::vector<BusFilter> filters;
  bool receive_errors = false;
  BusStats stats;

  bool accepts(const can::Frame& f) const {
    if (f.id & can::kErrFlag) return receive_errors;
    if (filters.empty()) return true;
    return std::any_of(filters.begin(), filters.end(), [&](const BusFilter& b) { return b.matches(f.id); });
  }
};

class InProcessEndpoint final : public Bus {
 public:
  explicit InProcessEndpoint(std::shared_ptr<InProcessBusHub> hub) : hub_(std::move(hub)) {
    std::lock_guard<std::mutex> lock(hub_->mutex_);
    hub_->queues_.push_back(&queue_);
  }
  ~InProcessEndpoint() override {
    std::lock_guard<std::mutex> lock(hub_->mutex_);
    auto& qs = hub_->queues_;
    qs.erase(std::remove(qs.begin(), qs.end(), &queue_), qs.end());
  }
  InProcessEndpoint(const InProcessEndpoint&) = delete;
  InProcessEndpoint& operator=(const InProcessEndpoint&) = delete;

  void set_filters(const std::vector<BusFilter>& filters, bool receive_errors) override {
    std::lock_guard<std::mutex> lock(hub_->mutex_);
    queue_.filters = filters;
    queue_.receive_errors = receive_errors;
  }

  bool send(const can::Frame& frame, std::string* error) override {
    if (frame.len > (frame.fd ? can::kFdMaxLen : can::kClassicMaxLen)) {
      std::lock_guard<std::mutex> lock(hub_->mutex_);
      ++queue_.stats.send_errors;
      if (error)
        *error = "frame length " + std::to_string(frame.len) + " is too long for a " +
                 (frame.fd ? "CAN FD" : "classic CAN") + " frame";
      return false;
    }
    hub_->deliver(frame, &queue_);
    return true;
  }

  Received receive(std::int64_t timeout_us) override {
    std::unique_lock<std::mutex> lock(hub_->mutex_);
    if (queue_.frames.empty() && timeout_us > 0 && hub_->monotonic_) {
      queue_.ready.wait_for(lock, std::chrono::microseconds(timeout_us), [&] { return !queue_.frames.empty(); });
    }
    if (queue_.frames.empty()) return {};
    Received r = queue_.frames.front();
    queue_.frames.pop_front();
    ++queue_.stats.received;
    return r;
  }

  BusStats stats() const override {
    std::lock_guard<std::mutex> lock(hub_->mutex_);
    return queue_.stats;
  }

 private:
  std::shared_ptr<InProcessBusHub> hub_;
  InProcessBusHub::Queue queue_;
};

std::unique_ptr<Bus> InProcessBusHub::open_endpoint() {
  return std::make_unique<InProcessEndpoint>(shared_from_this());
}

namespace {
double monotonic_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}
}  // namespace

double InProcessBusHub::time() const { return monotonic_ ? monotonic_seconds() : time_s_; }

void InProcessBusHub::deliver(const can::Frame& frame, Queue* from) {
  std::lock_guard<std::mutex> lock(mutex_);
  const double now = time();
  ++frames_;
  if (from) ++from->stats.sent;
  if (tap_) tap_(now, frame);
  for (Queue* q : queues_) {
    if (q == from) continue;
    if (!q->accepts(frame)) {
      ++q->stats.filtered_out;
      continue;
    }
    Received r;
    r.status = ReceiveStatus::kFrame;
    r.frame = frame;
    r.timestamp_s = now;
    q->frames.push_back(r);
    q->ready.notify_one();
  }
}

}  // namespace dsarl::sim
