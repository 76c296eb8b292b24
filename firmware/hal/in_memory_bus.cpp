#include "hal/in_memory_bus.hpp"

namespace trunk::fw {

InMemoryBus::InMemoryBus(const Config& config)
    : num_ports_(config.num_ports),
      ports_(new Port[config.num_ports]),
      fifo_storage_(new CanFrame[config.num_ports * config.queue_capacity]),
      tap_(config.tap_capacity > 0 ? new TapEntry[config.tap_capacity] : nullptr),
      tap_capacity_(config.tap_capacity) {
  for (size_t i = 0; i < num_ports_; ++i) {
    Port& p = ports_[i];
    p.bus_ = this;
    p.fifo_ = fifo_storage_.get() + i * config.queue_capacity;
    p.capacity_ = config.queue_capacity;
    p.index_ = i;
    p.open_ = true;
  }
  closed_port_.index_ = num_ports_;  // never open, no bus, no FIFO
}

InMemoryBus::Port& InMemoryBus::port(size_t node_index) {
  return node_index < num_ports_ ? ports_[node_index] : closed_port_;
}

bool InMemoryBus::Port::push(const CanFrame& frame) {
  if (!open_) {
    ++dropped_closed_;
    return false;
  }
  if (count_ == capacity_) {
    ++overruns_;
    return false;
  }
  fifo_[(head_ + count_) % capacity_] = frame;
  ++count_;
  return true;
}

CanStatus InMemoryBus::Port::send(const CanFrame& frame) {
  if (!open_ || bus_ == nullptr) return CanStatus::Closed;
  if (!is_valid_frame(frame)) return CanStatus::InvalidFrame;
  ++sent_;
  bus_->record(index_, frame);
  bus_->deliver(index_, frame);
  return CanStatus::Ok;
}

CanStatus InMemoryBus::Port::receive(CanFrame& out) {
  if (!open_ || bus_ == nullptr) return CanStatus::Closed;
  if (count_ == 0) return CanStatus::WouldBlock;
  out = fifo_[head_];
  head_ = (head_ + 1) % capacity_;
  --count_;
  ++received_;
  return CanStatus::Ok;
}

void InMemoryBus::deliver(size_t from_port, const CanFrame& frame) {
  for (size_t i = 0; i < num_ports_; ++i) {
    if (i != from_port) ports_[i].push(frame);
  }
}

void InMemoryBus::record(size_t from_port, const CanFrame& frame) {
  if (tap_count_ < tap_capacity_) {
    tap_[tap_count_] = TapEntry{sequence_, from_port, frame};
    ++tap_count_;
  } else if (tap_capacity_ > 0) {
    ++tap_dropped_;
  }
  ++sequence_;
}

bool InMemoryBus::inject(const CanFrame& frame, size_t to_port) {
  if (to_port >= num_ports_) return false;
  record(kInjected, frame);
  return ports_[to_port].push(frame);
}

void InMemoryBus::inject_all(const CanFrame& frame) {
  record(kInjected, frame);
  deliver(kInjected, frame);
}

const InMemoryBus::TapEntry& InMemoryBus::tap(size_t i) const {
  return i < tap_count_ ? tap_[i] : empty_entry_;
}

void InMemoryBus::clear_tap() {
  tap_count_ = 0;
  tap_dropped_ = 0;
}

}  // namespace trunk::fw
