// A CanPort that hands every received frame to an observer before passing it on: the twin's nodes
// read their commands through it while the HIL session, as one more bus participant, watches the
// host's commands and the firmware's status. Error frames and frames the port cannot represent are
// counted and skipped, so one bad frame does not end a receive loop.
#pragma once

#include <cstdint>
#include <functional>

#include "hal/can_port.hpp"
#include "hal/lockstep_turn.hpp"

namespace trunk::sim {

class ObservingPort final : public fw::CanPort {
 public:
  using Observer = std::function<void(const fw::CanFrame&)>;

  ObservingPort(fw::CanPort& inner, Observer observer) : inner_(inner), observer_(std::move(observer)) {}

  fw::CanStatus send(const fw::CanFrame& frame) override { return inner_.send(frame); }

  fw::CanStatus receive(fw::CanFrame& out) override {
    for (;;) {
      const fw::CanStatus s = inner_.receive(out);
      if (s == fw::CanStatus::BusError) {
        ++bus_errors_;
        continue;
      }
      if (s == fw::CanStatus::InvalidFrame) {
        ++invalid_frames_;
        continue;
      }
      if (s == fw::CanStatus::Ok && out.id == fw::kLockstepTurnId) {  // the fault gateway's, not the nodes'
        ++turns_;
        continue;
      }
      if (s == fw::CanStatus::Ok && observer_) observer_(out);
      return s;
    }
  }

  uint64_t bus_errors() const { return bus_errors_; }
  uint64_t invalid_frames() const { return invalid_frames_; }
  uint64_t turns() const { return turns_; }  // lockstep turn frames received (hal/lockstep_turn.hpp)

 private:
  fw::CanPort& inner_;
  Observer observer_;
  uint64_t bus_errors_ = 0;
  uint64_t invalid_frames_ = 0;
  uint64_t turns_ = 0;
};

}  // namespace trunk::sim
