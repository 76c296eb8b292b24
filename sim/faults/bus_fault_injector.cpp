#include "faults/bus_fault_injector.hpp"

#include <algorithm>
#include <cmath>

#include "trunk_can_meta.hpp"

namespace trunk::sim::faults {
namespace {
constexpr double kEps_s = 1e-9;
}

uint32_t can_frame_bits(uint8_t dlc) {
  const uint32_t n = std::min<uint32_t>(dlc, 8u);
  return 47u + 8u * n + (34u + 8u * n - 1u) / 4u;
}

BusFaultInjector::BusFaultInjector(fw::CanPort& inner, const std::vector<FaultSpec>& faults, double control_period_s)
    : inner_(&inner), period_s_(control_period_s) {
  uint64_t index = 0;
  for (const FaultSpec& f : faults) {
    ++index;
    if (!f.is_bus()) continue;
    Active a;
    a.spec = f;
    a.record.spec = f.text;
    a.record.kind = kind_name(f.kind);
    a.record.target = f.target;
    a.record.start_s = f.start_s;
    a.record.duration_s = f.duration_s;
    a.rng.seed(f.seed * 0x9E3779B97F4A7C15ull + index);
    a.burst_left = f.burst;
    faults_.push_back(std::move(a));
  }
}

std::vector<InjectionRecord> BusFaultInjector::records() const {
  std::vector<InjectionRecord> out;
  for (const Active& a : faults_) out.push_back(a.record);
  return out;
}

double BusFaultInjector::uniform(Active& a) { return static_cast<double>(a.rng() >> 11) * 0x1.0p-53; }

bool BusFaultInjector::matches(const Active& a, const fw::CanFrame& f, bool inbound) const {
  (void)inbound;
  if (!a.spec.active_at(t_s_)) return false;
  if (a.spec.kind == FaultKind::BusOff || a.spec.kind == FaultKind::Silent) return node_sends(a.spec.node, f.id);
  if (a.spec.kind == FaultKind::Babble) return false;
  return a.spec.frame_id < 0 || static_cast<uint32_t>(a.spec.frame_id) == f.id;
}

void BusFaultInjector::begin_cycle(double t_s) {
  t_s_ = t_s;
  // Bus capacity of this cycle; a babbler takes its share and floods the firmware's receive queue.
  budget_bits_ = 0.0;
  babbling_ = false;
  for (Active& a : faults_) {
    if (a.spec.kind != FaultKind::Babble || !a.spec.active_at(t_s)) continue;
    babbling_ = true;
    const double cycle_bits = static_cast<double>(can::meta::kBitrate_bps) * period_s_;
    budget_bits_ = cycle_bits * (1.0 - a.spec.load);
    fw::CanFrame b{};
    b.id = static_cast<uint32_t>(a.spec.frame_id);
    b.dlc = 8;
    const auto n = static_cast<uint64_t>(cycle_bits * a.spec.load / can_frame_bits(8));
    for (uint64_t i = 0; i < n && ready_in_.size() < 4 * kQueueDepth; ++i) ready_in_.push_back(b);
    note_applied(a.record, t_s, n);
  }
  // Deferred frames first (they waited for bus time), then what a delay releases now.
  std::deque<fw::CanFrame> out_now;
  out_now.swap(deferred_out_);
  for (const fw::CanFrame& f : out_now) (void)emit_outbound(f);
  std::deque<fw::CanFrame> in_now;
  in_now.swap(deferred_in_);
  for (const fw::CanFrame& f : in_now) emit_inbound(f);
  auto release = [&](std::vector<Timed>& v, bool inbound) {
    std::vector<Timed> keep;
    for (const Timed& d : v) {
      if (d.release_t_s <= t_s + kEps_s) {
        if (inbound) {
          emit_inbound(d.frame);
        } else {
          (void)emit_outbound(d.frame);
        }
      } else {
        keep.push_back(d);
      }
    }
    v.swap(keep);
  };
  release(delayed_out_, false);
  release(delayed_in_, true);
  // A reorder whose window closed gives its frame back.
  for (Active& a : faults_) {
    if (a.spec.kind == FaultKind::Reorder && a.holding && !a.spec.active_at(t_s)) {
      a.holding = false;
      if (node_sends(Node::Fw, a.held.id)) {
        (void)emit_outbound(a.held);
      } else {
        emit_inbound(a.held);
      }
    }
  }
}

bool BusFaultInjector::take_bus_time(const fw::CanFrame& frame) {
  if (!babbling_) return true;
  const double bits = can_frame_bits(frame.dlc);
  if (budget_bits_ < bits) return false;
  budget_bits_ -= bits;
  return true;
}

void BusFaultInjector::emit_inbound(const fw::CanFrame& frame) {
  if (!take_bus_time(frame)) {
    if (deferred_in_.size() < kQueueDepth) deferred_in_.push_back(frame);
    return;
  }
  ready_in_.push_back(frame);
}

fw::CanStatus BusFaultInjector::emit_outbound(const fw::CanFrame& frame) {
  if (!take_bus_time(frame)) {
    if (deferred_out_.size() < kQueueDepth) deferred_out_.push_back(frame);
    return fw::CanStatus::Ok;  // queued in the controller: the sender does not know yet
  }
  return inner_->send(frame);
}

void BusFaultInjector::apply(const fw::CanFrame& frame, bool inbound, std::vector<Timed>& out) {
  out.clear();
  out.push_back(Timed{0.0, frame});
  for (Active& a : faults_) {
    if (out.empty()) break;
    if (!matches(a, frame, inbound)) continue;
    const FaultSpec& s = a.spec;
    switch (s.kind) {
      case FaultKind::BusOff:
      case FaultKind::Silent:
        note_applied(a.record, t_s_, out.size());
        out.clear();
        break;
      case FaultKind::Drop: {
        bool drop = false;
        if (s.burst > 0) {
          if (a.burst_left > 0) {
            --a.burst_left;
            drop = true;
          }
        } else {
          drop = s.probability >= 1.0 || uniform(a) < s.probability;
        }
        if (drop) {
          note_applied(a.record, t_s_, out.size());
          out.clear();
        }
        break;
      }
      case FaultKind::WrongDlc:
        for (Timed& t : out) {
          const can::MessageMeta* m = can::meta::find(t.frame.id);
          const int dbc = m ? m->dlc : t.frame.dlc;
          t.frame.dlc = static_cast<uint8_t>(s.dlc >= 0 ? s.dlc : (dbc > 0 ? dbc - 1 : 1));
        }
        note_applied(a.record, t_s_, out.size());
        break;
      case FaultKind::Corrupt:
        for (Timed& t : out) {
          if (t.frame.dlc == 0) continue;
          if (s.probability < 1.0 && uniform(a) >= s.probability) continue;
          for (uint32_t b = 0; b < s.bits; ++b) {
            const uint32_t bit = static_cast<uint32_t>(a.rng() % (8u * t.frame.dlc));
            t.frame.data[bit / 8] = static_cast<uint8_t>(t.frame.data[bit / 8] ^ (1u << (bit % 8)));
          }
          note_applied(a.record, t_s_);
        }
        break;
      case FaultKind::Replay: {
        // After the frame, its copy from age_ms before (the newest one at least that old).
        const double age_s = s.age_ms * 1e-3;
        const fw::CanFrame* old = nullptr;
        for (const auto& h : a.history) {
          if (h.first <= t_s_ - age_s + kEps_s) old = &h.second;
        }
        if (old != nullptr) {
          out.push_back(Timed{0.0, *old});
          note_applied(a.record, t_s_);
        }
        break;
      }
      case FaultKind::Duplicate: {
        if (s.probability < 1.0 && uniform(a) >= s.probability) break;
        const size_t n = out.size();
        for (size_t i = 0; i < n; ++i) out.push_back(out[i]);
        note_applied(a.record, t_s_, n);
        break;
      }
      case FaultKind::Reorder: {
        if (!a.holding) {
          a.held = out.front().frame;
          a.holding = true;
          out.erase(out.begin());
        } else {
          out.push_back(Timed{0.0, a.held});
          a.holding = false;
          note_applied(a.record, t_s_);
        }
        break;
      }
      case FaultKind::Delay:
        for (Timed& t : out) t.release_t_s = std::max(t.release_t_s, s.delay_ms * 1e-3);
        note_applied(a.record, t_s_, out.size());
        break;
      default:
        break;
    }
  }
  // Every replay fault keeps the history of its frames (as they were sent, before any fault).
  for (Active& a : faults_) {
    if (a.spec.kind != FaultKind::Replay) continue;
    if (!(a.spec.frame_id < 0 || static_cast<uint32_t>(a.spec.frame_id) == frame.id)) continue;
    a.history.emplace_back(t_s_, frame);
    const double keep_s = a.spec.age_ms * 1e-3 + 2.0 * period_s_;
    while (!a.history.empty() && a.history.front().first < t_s_ - keep_s) a.history.pop_front();
  }
}

fw::CanStatus BusFaultInjector::send(const fw::CanFrame& frame) {
  if (faults_.empty()) return inner_->send(frame);
  for (const Active& a : faults_) {
    if (a.spec.kind == FaultKind::BusOff && a.spec.node == Node::Fw && a.spec.active_at(t_s_)) {
      apply(frame, false, scratch_);  // counts it
      return fw::CanStatus::BusError;
    }
  }
  apply(frame, false, scratch_);
  fw::CanStatus status = fw::CanStatus::Ok;
  for (const Timed& t : scratch_) {
    if (t.release_t_s > 0.0) {
      delayed_out_.push_back(Timed{t_s_ + t.release_t_s, t.frame});
    } else {
      const fw::CanStatus s = emit_outbound(t.frame);
      if (s != fw::CanStatus::Ok) status = s;
    }
  }
  return status;
}

fw::CanStatus BusFaultInjector::receive(fw::CanFrame& out) {
  if (faults_.empty()) return inner_->receive(out);
  while (ready_in_.empty()) {
    fw::CanFrame f{};
    const fw::CanStatus status = inner_->receive(f);
    if (status != fw::CanStatus::Ok) return status;
    bool fw_off = false;
    for (Active& a : faults_) {
      if (a.spec.kind == FaultKind::BusOff && a.spec.node == Node::Fw && a.spec.active_at(t_s_)) {
        fw_off = true;
        note_applied(a.record, t_s_);
      }
    }
    if (fw_off) continue;  // a node in bus-off hears nothing either
    apply(f, true, scratch_);
    for (const Timed& t : scratch_) {
      if (t.release_t_s > 0.0) {
        delayed_in_.push_back(Timed{t_s_ + t.release_t_s, t.frame});
      } else {
        emit_inbound(t.frame);
      }
    }
  }
  out = ready_in_.front();
  ready_in_.pop_front();
  return fw::CanStatus::Ok;
}

}  // namespace trunk::sim::faults
