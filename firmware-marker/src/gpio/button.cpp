#include "paonav/marker/gpio/button.h"

namespace paonav::marker::gpio {

void Debouncer::edge(bool active, TimeNs t) {
  level_ = active;
  lastEdge_ = t;
}

bool Debouncer::pressed(TimeNs now) {
  if (level_ == debounced_ || now - lastEdge_ < stable_) return false;
  debounced_ = level_;
  return debounced_;
}

Button::Button(std::unique_ptr<GpioInput> input, TimeNs debounceTime)
    : input_(std::move(input)), debouncer_(debounceTime, false) {
  if (auto v = input_->read(); v) debouncer_ = Debouncer(debounceTime, *v);
}

Result<bool> Button::poll(TimeNs now) {
  PAONAV_ASSIGN_OR_RETURN(std::vector<GpioEdge> edges, input_->pollEdges());
  bool press = false;
  for (const GpioEdge& e : edges) {
    // An edge older than the stable time with a later edge is bounce;
    // evaluate the level that held up to each edge first.
    press = debouncer_.pressed(e.timeNs) || press;
    debouncer_.edge(e.active, e.timeNs);
  }
  press = debouncer_.pressed(now) || press;
  if (press) ++presses_;
  return press;
}

}  // namespace paonav::marker::gpio
