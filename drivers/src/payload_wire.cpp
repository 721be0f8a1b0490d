#include "vcm/drivers/payload_wire.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "vcm/core/validate.hpp"

namespace vcm::drivers {
namespace pf = payload_frames;

namespace {

std::string trip_text(const std::string& name, double current_a, double limit_a) {
  char buf[128];
  std::snprintf(buf, sizeof buf, ": over-current %.1f A (limit %.1f A): switched off, latched",
                current_a, limit_a);
  return name + buf;
}

uint8_t next(uint8_t* c) {
  *c = static_cast<uint8_t>((*c + 1) & 0x0F);
  return *c;
}

}  // namespace

void PayloadWireOptions::validate() const {
  const check::Fields f("PayloadWireOptions");
  f.require(check::positive(pan_tilt_report_hz) && pan_tilt_report_hz <= 200.0,
            "pan_tilt_report_hz", "must be in (0, 200]");
  f.require(check::positive(load_report_hz) && load_report_hz <= 100.0, "load_report_hz",
            "must be in (0, 100]");
  f.require(check::in_range(name_period_s, 0.01, 60.0), "name_period_s", "must be in [0.01, 60]");
  f.require(check::positive(report_timeout_s), "report_timeout_s", "must be > 0");
  f.require(check::positive(resync_after_s), "resync_after_s", "must be > 0");
  f.require(check::positive(retry_s), "retry_s", "must be > 0");
  f.require(max_tries >= 1 && max_tries <= 7, "max_tries",
            "must be in [1, 7] (the counter's window)");
  limits.validate();
}

bool CounterCheck::accept(uint8_t c, double now, double resync_s) {
  if (have && now - t <= resync_s && !dbw::counter_advanced(last, c)) return false;
  have = true;
  last = c;
  t = now;
  return true;
}

// ---- the vehicle's end ---------------------------------------------------------------------

PayloadWireServer::PayloadWireServer(Payloads& device, const PayloadWireOptions& options)
    : dev_(device), opt_((options.validate(), options)) {}

bool PayloadWireServer::receive(const dbw::CanFrame& f, double t) {
  if (!pf::is_payload_id(f.id)) return false;
  ++counts_.frames_in;
  auto reject = [&](const std::string& why) {
    ++counts_.rejected;
    counts_.last_reject = why;
    return true;
  };
  const pf::PayloadDecoded d = pf::decode_payload(f);
  if (d.status != dbw::DecodeStatus::kOk) return reject(d.reason);
  if (const auto* c = std::get_if<pf::PanTiltCommand>(&d.message)) {
    if (!pan_tilt_in_.accept(c->counter, t, opt_.resync_after_s)) {
      return reject("pan-tilt command: counter did not advance");
    }
    pan_tilt_acked_ = true;
    pan_tilt_ack_ = c->counter;
    // A value at a limit may arrive beyond it by the frame's resolution (1e-4): taken as the limit.
    const PanTiltLimits& lim = dev_.limits();
    auto snap = [](double v, double lo, double hi) {
      if (v > hi && v <= hi + 1e-4) return hi;
      if (v < lo && v >= lo - 1e-4) return lo;
      return v;
    };
    const PayloadResult r =
        dev_.command_pan_tilt({snap(c->pan_rad, lim.pan_min_rad, lim.pan_max_rad),
                               snap(c->tilt_rad, lim.tilt_min_rad, lim.tilt_max_rad),
                               snap(c->rate_rad_s, 0.0, lim.max_rate_rad_s)});
    last_refused_ = !r.ok();
    if (r.ok()) {
      ++counts_.applied;
    } else {
      ++counts_.refused;
      refusals_.push_back("pan-tilt command refused: " + r.message);
    }
    return true;
  }
  if (const auto* c = std::get_if<pf::LoadCommand>(&d.message)) {
    if (!load_in_.accept(c->counter, t, opt_.resync_after_s)) {
      return reject("load command: counter did not advance");
    }
    const PayloadState s = dev_.state();
    if (c->channel >= s.loads.size()) {
      ++counts_.refused;
      refusals_.push_back("load command refused: no channel " + std::to_string(c->channel));
      return true;
    }
    load_acked_[c->channel] = true;
    load_ack_[c->channel] = c->counter;
    const std::string& name = s.loads[c->channel].name;
    const PayloadResult r = c->action == pf::LoadAction::kResetFault
                                ? dev_.reset_fault(name)
                                : dev_.command_load(name, c->action == pf::LoadAction::kOn);
    if (r.ok()) {
      ++counts_.applied;
    } else {
      ++counts_.refused;
      refusals_.push_back("load command refused: " + r.message);
    }
    return true;
  }
  return reject("id " + std::to_string(f.id) +
                " is a report: the vehicle sends it, never takes it");
}

void PayloadWireServer::tick(double t, std::vector<dbw::CanFrame>* out) {
  const bool pt_due = t >= next_pan_tilt_;
  const bool load_due = t >= next_load_;
  const bool name_due = t >= next_name_;
  if (!pt_due && !load_due && !name_due) return;
  const PayloadState s = dev_.state();
  if (pt_due) {
    next_pan_tilt_ = std::max(next_pan_tilt_ + 1.0 / opt_.pan_tilt_report_hz, t);
    pf::PanTiltReport r;
    r.pan_rad = std::clamp(s.pan_tilt.pan_rad, -3.2767, 3.2767);
    r.tilt_rad = std::clamp(s.pan_tilt.tilt_rad, -3.2767, 3.2767);
    r.fitted = s.pan_tilt.available;
    r.moving = s.pan_tilt.moving;
    r.refused = last_refused_;
    r.acked = pan_tilt_acked_;
    r.ack = pan_tilt_ack_;
    r.counter = next(&pan_tilt_out_);
    out->push_back(pf::encode(r));
  }
  const size_t n = std::min<size_t>(s.loads.size(), pf::kMaxChannels);
  if (load_due) {
    next_load_ = std::max(next_load_ + 1.0 / opt_.load_report_hz, t);
    for (size_t i = 0; i < n; ++i) {
      const LoadState& l = s.loads[i];
      pf::LoadReport r;
      r.channel = static_cast<uint8_t>(i);
      r.channels = static_cast<uint8_t>(n);
      r.on = l.on;
      r.fault = l.fault;
      r.current_a = std::max(0.0, l.current_a);
      r.fault_current_a = std::max(0.0, l.fault_current_a);
      r.acked = load_acked_[i];
      r.ack = load_ack_[i];
      r.counter = next(&load_out_);
      out->push_back(pf::encode(r));
    }
  }
  if (name_due) {
    next_name_ = std::max(next_name_ + opt_.name_period_s, t);
    for (size_t i = 0; i < n; ++i) {
      const LoadState& l = s.loads[i];
      for (uint8_t part = 0; part < pf::kNameParts; ++part) {
        pf::LoadName m;
        m.channel = static_cast<uint8_t>(i);
        m.part = part;
        for (size_t k = 0; k < 4; ++k) {
          const size_t at = 4u * part + k;
          m.chars[k] = at < l.name.size() ? l.name[at] : '\0';
        }
        m.limit_a = std::clamp(l.limit_a, 0.0, 127.5);
        m.counter = next(&name_out_);
        out->push_back(pf::encode(m));
      }
    }
  }
}

void PayloadWireServer::take_refusals(std::vector<std::string>* out) {
  for (std::string& r : refusals_) out->push_back(std::move(r));
  refusals_.clear();
}

// ---- the module's end ----------------------------------------------------------------------

WirePayloads::WirePayloads(const PayloadWireOptions& options, Send send, Clock clock)
    : opt_((options.validate(), options)), send_(std::move(send)), clock_(std::move(clock)) {
  if (!send_ || !clock_) throw std::invalid_argument("WirePayloads: a sender and a clock needed");
}

bool WirePayloads::receive(const dbw::CanFrame& f, double t) {
  if (!pf::is_payload_id(f.id)) return false;
  ++counts_.frames_in;
  auto reject = [&](const std::string& why) {
    ++counts_.rejected;
    counts_.last_reject = why;
    return true;
  };
  const pf::PayloadDecoded d = pf::decode_payload(f);
  if (d.status != dbw::DecodeStatus::kOk) return reject(d.reason);
  if (const auto* r = std::get_if<pf::PanTiltReport>(&d.message)) {
    if (!pan_tilt_in_.accept(r->counter, t, opt_.resync_after_s)) {
      return reject("pan-tilt report: counter did not advance");
    }
    if (r->refused && !(have_report_ && report_.refused)) {
      events_.push_back("pan-tilt: the head refused the command");
    }
    report_ = *r;
    report_t_ = t;
    have_report_ = true;
    follow_up(&pending_pan_tilt_, r->acked, r->ack, t, &pan_tilt_out_, "pan-tilt command");
    return true;
  }
  if (const auto* r = std::get_if<pf::LoadReport>(&d.message)) {
    if (!load_in_.accept(r->counter, t, opt_.resync_after_s)) {
      return reject("load report: counter did not advance");
    }
    if (channels_.size() != r->channels) channels_.resize(r->channels);
    Channel& c = channels_[r->channel];
    const bool was_fault = c.reported && c.state.fault;
    c.state.on = r->on;
    c.state.current_a = r->current_a;
    c.state.fault = r->fault;
    c.state.fault_current_a = r->fault_current_a;
    const std::string who =
        c.state.name.empty() ? "load channel " + std::to_string(r->channel) : c.state.name;
    if (r->fault && !was_fault) {
      events_.push_back(trip_text(who, r->fault_current_a, c.state.limit_a));
    } else if (!r->fault && was_fault) {
      events_.push_back(who + ": fault cleared");
    }
    c.reported = true;
    follow_up(&c.pending, r->acked, r->ack, t, &load_out_, who + " command");
    return true;
  }
  if (const auto* r = std::get_if<pf::LoadName>(&d.message)) {
    if (!name_in_.accept(r->counter, t, opt_.resync_after_s)) {
      return reject("load name: counter did not advance");
    }
    if (r->channel >= channels_.size()) channels_.resize(r->channel + 1u);
    Channel& c = channels_[r->channel];
    c.parts[r->part] = r->chars;
    c.parts_seen |= 1u << r->part;
    c.state.limit_a = r->limit_a;
    if (c.parts_seen == (1u << pf::kNameParts) - 1u) {
      std::string name;
      for (const auto& p : c.parts) {
        for (char ch : p) {
          if (ch == '\0') break;
          name += ch;
        }
        if (std::find(p.begin(), p.end(), '\0') != p.end()) break;
      }
      c.state.name = name;
    }
    return true;
  }
  return reject("id " + std::to_string(f.id) +
                " is a command: the module sends it, never takes it");
}

PayloadResult WirePayloads::command_pan_tilt(const PanTiltCommand& c) {
  if (!have_report_ || clock_() - report_t_ > opt_.report_timeout_s || !report_.fitted) {
    return {PayloadStatus::kNotAvailable, "no pan-tilt head reports"};
  }
  PayloadResult r = check_limits(c, opt_.limits);
  if (!r.ok()) return r;
  pf::PanTiltCommand m;
  m.pan_rad = c.pan_rad;
  m.tilt_rad = c.tilt_rad;
  m.rate_rad_s = std::max(1e-4, c.rate_rad_s);
  m.counter = next(&pan_tilt_out_);
  if (!send_(pf::encode(m))) return {PayloadStatus::kNotAvailable, "the frame was not sent"};
  command_ = c;
  commanded_ = true;
  pending_pan_tilt_ = {true, m, clock_(), 1};
  return {};
}

template <class Frame>
void WirePayloads::follow_up(Pending<Frame>* p, bool acked, uint8_t ack, double t, uint8_t* counter,
                             const std::string& what) {
  if (!p->active) return;
  if (acked && ack == p->frame.counter) {
    p->active = false;
    return;
  }
  if (t - p->sent_t < opt_.retry_s) return;
  if (p->tries >= opt_.max_tries) {
    p->active = false;
    events_.push_back(what + ": not acknowledged after " + std::to_string(p->tries) + " sends");
    return;
  }
  p->frame.counter = next(counter);
  send_(pf::encode(p->frame));
  p->sent_t = t;
  ++p->tries;
  ++counts_.resent;
}

int WirePayloads::find(const std::string& name) const {
  for (size_t i = 0; i < channels_.size(); ++i) {
    if (!channels_[i].state.name.empty() && channels_[i].state.name == name) {
      return static_cast<int>(i);
    }
  }
  return -1;
}

PayloadResult WirePayloads::send_load(const std::string& name, pf::LoadAction a) {
  const int i = find(name);
  if (i < 0) return {PayloadStatus::kUnknownLoad, "no load named '" + name + "'"};
  const Channel& c = channels_[static_cast<size_t>(i)];
  if (a == pf::LoadAction::kOn && c.state.fault) {
    return {PayloadStatus::kFaulted,
            name + ": over-current fault latched (reset it or switch it off)"};
  }
  pf::LoadCommand m;
  m.channel = static_cast<uint8_t>(i);
  m.action = a;
  m.counter = next(&load_out_);
  if (!send_(pf::encode(m))) return {PayloadStatus::kNotAvailable, "the frame was not sent"};
  channels_[static_cast<size_t>(i)].pending = {true, m, clock_(), 1};
  return {};
}

PayloadResult WirePayloads::command_load(const std::string& name, bool on) {
  return send_load(name, on ? pf::LoadAction::kOn : pf::LoadAction::kOff);
}

PayloadResult WirePayloads::reset_fault(const std::string& name) {
  return send_load(name, pf::LoadAction::kResetFault);
}

PayloadState WirePayloads::state() const {
  PayloadState s;
  s.t = clock_();
  s.pan_tilt.t = report_t_;
  s.pan_tilt.available = have_report_ && report_.fitted && s.t - report_t_ <= opt_.report_timeout_s;
  s.pan_tilt.pan_rad = report_.pan_rad;
  s.pan_tilt.tilt_rad = report_.tilt_rad;
  s.pan_tilt.moving = report_.moving;
  if (commanded_) {
    s.pan_tilt.command = command_;
  } else {
    s.pan_tilt.command = {report_.pan_rad, report_.tilt_rad, opt_.limits.max_rate_rad_s};
  }
  for (const Channel& c : channels_) {
    if (c.reported && !c.state.name.empty()) s.loads.push_back(c.state);
  }
  return s;
}

void WirePayloads::take_events(std::vector<std::string>* out) {
  for (std::string& e : events_) out->push_back(std::move(e));
  events_.clear();
}

}  // namespace vcm::drivers
