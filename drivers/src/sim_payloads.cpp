#include "vcm/drivers/sim_payloads.hpp"

#include "vcm/core/units.hpp"

namespace vcm::drivers {
namespace {

class SimPayloads final : public Payloads {
 public:
  explicit SimPayloads(sim::Simulator& s)
      : sim_(s), m_(*s.payloads()), limits_(limits_of(m_.params().pan_tilt)) {}

  PayloadResult command_pan_tilt(const PanTiltCommand& c) override {
    if (!m_.params().pan_tilt.fitted) return {PayloadStatus::kNotAvailable, "no pan-tilt head"};
    PayloadResult r = check_limits(c, limits_);
    if (!r.ok()) return r;
    std::string why;
    if (!m_.command_pan_tilt(c.pan_rad, c.tilt_rad, c.rate_rad_s, &why)) {
      return {PayloadStatus::kOutOfRange, why};
    }
    return {};
  }

  PayloadResult command_load(const std::string& name, bool on) override {
    const auto i = m_.find(name);
    if (!i) return {PayloadStatus::kUnknownLoad, "no load named '" + name + "'"};
    std::string why;
    if (!m_.command_load(*i, on, &why)) return {PayloadStatus::kFaulted, why};
    return {};
  }

  PayloadResult reset_fault(const std::string& name) override {
    const auto i = m_.find(name);
    if (!i) return {PayloadStatus::kUnknownLoad, "no load named '" + name + "'"};
    std::string why;
    m_.reset_fault(*i, &why);
    return {};
  }

  PayloadState state() const override {
    PayloadState s;
    s.t = sim_.now();
    const sim::PayloadsModel::Head& h = m_.head();
    s.pan_tilt.t = s.t;
    s.pan_tilt.available = m_.params().pan_tilt.fitted;
    s.pan_tilt.pan_rad = h.pan;
    s.pan_tilt.tilt_rad = h.tilt;
    s.pan_tilt.command = {h.target_pan, h.target_tilt, h.rate};
    s.pan_tilt.moving = h.moving;
    for (size_t i = 0; i < m_.loads().size(); ++i) {
      const sim::PayloadsModel::Load& l = m_.loads()[i];
      LoadState ls;
      ls.name = m_.params().loads[i].name;
      ls.on = l.on;
      ls.current_a = l.current_a;
      ls.limit_a = m_.params().loads[i].limit_a;
      ls.fault = l.fault;
      ls.fault_current_a = l.fault_current_a;
      s.loads.push_back(std::move(ls));
    }
    return s;
  }

  const PanTiltLimits& limits() const override { return limits_; }

  void take_events(std::vector<std::string>* out) override {
    for (std::string& e : m_.take_events()) out->push_back(std::move(e));
  }

 private:
  sim::Simulator& sim_;
  sim::PayloadsModel& m_;
  PanTiltLimits limits_;
};

}  // namespace

PanTiltLimits limits_of(const sim::PanTiltParams& p) {
  PanTiltLimits l;
  l.pan_min_rad = deg_to_rad(p.pan_min_deg);
  l.pan_max_rad = deg_to_rad(p.pan_max_deg);
  l.tilt_min_rad = deg_to_rad(p.tilt_min_deg);
  l.tilt_max_rad = deg_to_rad(p.tilt_max_deg);
  l.max_rate_rad_s = deg_to_rad(p.max_rate_dps);
  return l;
}

std::unique_ptr<Payloads> make_sim_payloads(sim::Simulator& sim) {
  if (!sim.payloads()) return nullptr;
  return std::make_unique<SimPayloads>(sim);
}

}  // namespace vcm::drivers
