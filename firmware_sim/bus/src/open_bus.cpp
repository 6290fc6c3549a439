#include "dsarl/bus/open_bus.hpp"

#include <stdexcept>

#include "dsarl/bus/socketcan_bus.hpp"

namespace dsarl::sim {

std::unique_ptr<Bus> open_bus(const std::string& spec, const BusOpenOptions& options) {
  const std::string socketcan = "socketcan:";
  if (spec.compare(0, socketcan.size(), socketcan) == 0) {
    SocketCanOptions o;
    o.fd = options.fd;
    o.filters = options.filters;
    o.receive_errors = options.receive_errors;
    return open_socketcan_bus(spec.substr(socketcan.size()), o);
  }
  if (spec == "inprocess") {
    static const std::shared_ptr<InProcessBusHub> hub = [] {
      auto h = InProcessBusHub::create();
      h->use_monotonic_clock();
      return h;
    }();
    auto bus = hub->open_endpoint();
    bus->set_filters(options.filters, options.receive_errors);
    return bus;
  }
  throw std::invalid_argument("--bus " + spec + ": expected socketcan:IFACE (e.g. socketcan:vcan0) or inprocess");
}

}  // namespace dsarl::sim
