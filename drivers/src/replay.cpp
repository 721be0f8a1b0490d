#include "vcm/drivers/replay.hpp"

#include <cmath>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "vcm/core/error.hpp"
#include "vcm/drivers/recording.hpp"

namespace vcm::drivers {

struct ReplayDevices::StepDevices {
  std::vector<EncoderReading> enc;
  std::vector<ImuReading> imu;
  std::vector<HealthReading> health;
  std::vector<GnssFix> gnss;
  std::vector<DbwFeedback> fb;
};

struct ReplayDevices::Queues {
  virtual ~Queues() = default;
  const StepDevices* cur = nullptr;
  DbwFeedback feedback;
  double counts_per_rev = 0.0, sprocket_radius_m = 0.0;
  DbwCommand sent;
  bool sent_this_step = false;
};

namespace {

using Q = ReplayDevices::Queues;

class ReplayDbw final : public DriveByWire {
 public:
  explicit ReplayDbw(Q* q) : q_(q) {}
  void send(const DbwCommand& cmd) override {
    if (!cmd.valid()) throw std::invalid_argument("replay DriveByWire: invalid command");
    q_->sent = cmd;
    q_->sent_this_step = true;
  }
  DbwFeedback feedback() const override { return q_->feedback; }

 private:
  Q* q_;
};
class ReplayEncoders final : public Encoders {
 public:
  explicit ReplayEncoders(Q* q) : q_(q) {}
  void read(std::vector<EncoderReading>* out) override {
    if (q_->cur) out->insert(out->end(), q_->cur->enc.begin(), q_->cur->enc.end());
  }
  double counts_per_rev() const override { return q_->counts_per_rev; }
  double sprocket_radius_m() const override { return q_->sprocket_radius_m; }

 private:
  Q* q_;
};
class ReplayGnss final : public Gnss {
 public:
  explicit ReplayGnss(Q* q) : q_(q) {}
  void read(std::vector<GnssFix>* out) override {
    if (q_->cur) out->insert(out->end(), q_->cur->gnss.begin(), q_->cur->gnss.end());
  }

 private:
  Q* q_;
};
class ReplayImu final : public Imu {
 public:
  explicit ReplayImu(Q* q) : q_(q) {}
  void read(std::vector<ImuReading>* out) override {
    if (q_->cur) out->insert(out->end(), q_->cur->imu.begin(), q_->cur->imu.end());
  }

 private:
  Q* q_;
};

class ReplayHealth final : public Health {
 public:
  explicit ReplayHealth(Q* q) : q_(q) {}
  void read(std::vector<HealthReading>* out) override {
    if (q_->cur) out->insert(out->end(), q_->cur->health.begin(), q_->cur->health.end());
  }

 private:
  Q* q_;
};

struct Owned {
  ReplayDbw dbw;
  ReplayEncoders enc;
  ReplayGnss gnss;
  ReplayImu imu;
  ReplayHealth health;
  explicit Owned(Q* q) : dbw(q), enc(q), gnss(q), imu(q), health(q) {}
};

double meta_number(const std::string& path, const std::map<std::string, std::string>& m,
                   const char* key) {
  const auto it = m.find(key);
  if (it == m.end()) {
    throw ConfigError(path + ": metadata vcm.recording: no key " + key + " (not a vcm recording?)");
  }
  size_t used = 0;
  double v = 0.0;
  try {
    v = std::stod(it->second, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != it->second.size() || !std::isfinite(v) || v <= 0.0) {
    throw ConfigError(path + ": metadata vcm.recording: " + key + " = \"" + it->second +
                      "\": expected a number > 0");
  }
  return v;
}

}  // namespace

// The devices live with the queues (one allocation, stable addresses).
struct ReplayQueuesAndDevices : ReplayDevices::Queues {
  Owned dev{this};
};

ReplayDevices::ReplayDevices(const std::string& path) : path_(path) {
  const mcap::File f = mcap::read_file(path);
  bool found = false;
  for (const auto& [name, md] : f.metadata) {
    if (name == "vcm.recording") {
      meta_ = md;
      found = true;
    }
  }
  if (!found) throw ConfigError(path + ": no vcm.recording metadata: not a vcm recording");
  const auto src = meta_.find("source");
  if (src != meta_.end() && src->second == "vehicle") {
    throw ConfigError(path +
                      ": a recording of vcm vehicle (the vehicle's sensors and the applied "
                      "commands, no estimate to step by): replay the module's recording (vcm "
                      "drive --record or vcm sim --record)");
  }
  auto q = std::make_unique<ReplayQueuesAndDevices>();
  q->counts_per_rev = meta_number(path, meta_, "encoder_counts_per_rev");
  q->sprocket_radius_m = meta_number(path, meta_, "sprocket_radius_m");
  q_ = std::move(q);

  // Device topics -> kinds; the step's own topics are kept as text.
  const mcap::ChannelInfo* est = f.channel(kTopicEstimate);
  if (!est) throw ConfigError(path + ": no " + std::string(kTopicEstimate) + " channel");
  StepDevices pending;
  size_t index = 0;
  for (const mcap::Message& m : f.messages) {
    ++index;
    const std::string& topic = f.channels.at(m.channel_id).topic;
    try {
      if (topic == kTopicEncoders) {
        pending.enc.push_back(encoder_reading_from_json(m.data));
      } else if (topic == kTopicImu) {
        pending.imu.push_back(imu_reading_from_json(m.data));
      } else if (topic == kTopicHealth) {
        pending.health.push_back(health_reading_from_json(m.data));
      } else if (topic == kTopicGnss) {
        pending.gnss.push_back(gnss_fix_from_json(m.data));
      } else if (topic == kTopicDbwFeedback) {
        pending.fb.push_back(dbw_feedback_from_json(m.data));
      } else if (m.channel_id == est->id) {
        ReplayStep s;
        const nlohmann::json j = nlohmann::json::parse(m.data, nullptr, false);
        if (!j.is_object() || !j.contains("step_t") || !j["step_t"].is_number()) {
          throw std::invalid_argument("missing field step_t");
        }
        s.t = j["step_t"].get<double>();
        s.messages[topic] = m.data;
        steps_.push_back(std::move(s));
        step_devs_.push_back(std::move(pending));
        pending = StepDevices{};
      } else if (!steps_.empty() && topic.rfind("/vcm/", 0) == 0) {
        // The step's other runtime messages come after its estimate.
        steps_.back().messages[topic] = m.data;
      }
    } catch (const std::exception& e) {
      throw ConfigError(path + ": message " + std::to_string(index) + " on " + topic + ": " +
                        e.what());
    }
  }
  if (steps_.empty()) throw ConfigError(path + ": no recorded control step");
}

ReplayDevices::~ReplayDevices() = default;

bool ReplayDevices::next_step() {
  const size_t next = cur_ + 1;
  if (next >= steps_.size()) {
    q_->cur = nullptr;
    return false;
  }
  cur_ = next;
  const StepDevices& d = step_devs_[cur_];
  q_->cur = &d;
  if (!d.fb.empty()) q_->feedback = d.fb.back();
  q_->sent_this_step = false;
  return true;
}

DriveByWire& ReplayDevices::dbw() {
  return static_cast<ReplayQueuesAndDevices*>(q_.get())->dev.dbw;
}
Encoders& ReplayDevices::encoders() {
  return static_cast<ReplayQueuesAndDevices*>(q_.get())->dev.enc;
}
Gnss& ReplayDevices::gnss() {
  return static_cast<ReplayQueuesAndDevices*>(q_.get())->dev.gnss;
}
Health& ReplayDevices::health() {
  return static_cast<ReplayQueuesAndDevices*>(q_.get())->dev.health;
}

Imu& ReplayDevices::imu() {
  return static_cast<ReplayQueuesAndDevices*>(q_.get())->dev.imu;
}
const DbwCommand& ReplayDevices::sent() const {
  return q_->sent;
}
bool ReplayDevices::sent_this_step() const {
  return q_->sent_this_step;
}

}  // namespace vcm::drivers
