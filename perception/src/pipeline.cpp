// The three-thread perception pipeline: A stereo, B laser, C fusion in sequence order.
#include "vcm/perception/pipeline.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <exception>
#include <limits>
#include <map>
#include <mutex>
#include <stdexcept>
#include <thread>
#include <utility>

namespace vcm::perception {
namespace {

using SteadyClock = std::chrono::steady_clock;

double ms_between(SteadyClock::time_point a, SteadyClock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

template <typename Frame>
struct Job {
  uint64_t seq;
  Frame frame;
  Pose2 pose;
};

}  // namespace

void PipelineOptions::validate() const {
  if (queue_capacity < 1) {
    throw std::invalid_argument("PipelineOptions.queue_capacity must be >= 1, got " +
                                std::to_string(queue_capacity));
  }
  laser.validate();
  stereo.validate();
  fusion.validate();
  tracker.validate();
}

struct Pipeline::Impl {
  PipelineOptions o;
  OccupancyFusion fusion;
  ObstacleTracker tracker;  // thread C only
  mutable std::mutex m;
  std::condition_variable cv;
  std::deque<Job<LaserScan>> laser_q;
  std::deque<Job<StereoFrame>> stereo_q;
  std::map<uint64_t, Observation> ready;  // reorder buffer, by sequence number
  std::map<uint64_t, SteadyClock::time_point> pushed_at;
  uint64_t next_seq = 0;
  uint64_t next_fuse = 0;
  std::shared_ptr<const GridMap> latest;
  double latest_t = std::numeric_limits<double>::quiet_NaN();  // newest fused frame's t
  uint64_t dropped = 0;                                        // try_push() found it full
  std::shared_ptr<const ObstacleTracker>
      published_tracker;  // thread C's, after its last laser frame
  bool reset_tracks = false;
  std::vector<FrameTiming> timings;
  std::vector<SteadyClock::time_point> push_tp, publish_tp;
  std::exception_ptr error;
  bool stop = false;
  std::thread ta, tb, tc;

  Impl(const PipelineOptions& opt, const Vec2& size, const Vec2& origin)
      : o((opt.validate(), opt)), fusion(opt.fusion, size, origin), tracker(opt.tracker) {
    latest = std::make_shared<const GridMap>(fusion.snapshot());
  }

  void rethrow_locked() const {
    if (error) std::rethrow_exception(error);
  }

  /// Fuses one observation and publishes its snapshot (caller holds no lock; only thread C or
  /// the synchronous caller fuses).
  void fuse(Observation&& obs, SteadyClock::time_point pushed) {
    const auto t0 = SteadyClock::now();
    fusion.apply(obs);
    // Only this thread replaces `latest`, so reading it here needs no lock.
    auto snap = std::make_shared<const GridMap>(fusion.snapshot(latest.get()));
    const bool laser = obs.source == Source::kLaser;
    std::shared_ptr<const ObstacleTracker> tracks;
    if (laser) {
      bool reset = false;
      {
        std::lock_guard<std::mutex> lk(m);
        std::swap(reset, reset_tracks);
      }
      if (reset) tracker.reset();
      tracker.update(obs);
      tracks = std::make_shared<const ObstacleTracker>(tracker);
    }
    const auto t1 = SteadyClock::now();
    FrameTiming ft;
    ft.seq = obs.seq;
    ft.source = obs.source;
    ft.t = obs.t;
    ft.process_ms = obs.process_ms;
    ft.fusion_ms = ms_between(t0, t1);
    ft.latency_ms = ms_between(pushed, t1);
    std::lock_guard<std::mutex> lk(m);
    latest = std::move(snap);
    latest_t = std::isnan(latest_t) ? obs.t : std::max(latest_t, obs.t);
    if (laser && !reset_tracks) published_tracker = std::move(tracks);
    timings.push_back(ft);
    push_tp.push_back(pushed);
    publish_tp.push_back(t1);
    ++next_fuse;
    cv.notify_all();
  }

  template <typename Frame, typename Fn>
  void stage_loop(std::deque<Job<Frame>>* q, Fn process) {
    for (;;) {
      Job<Frame> job;
      {
        std::unique_lock<std::mutex> lk(m);
        cv.wait(lk, [&] { return stop || !q->empty(); });
        if (stop) return;
        job = std::move(q->front());
        q->pop_front();
        cv.notify_all();  // room in the queue
      }
      try {
        Observation obs = process(job);
        obs.seq = job.seq;
        std::lock_guard<std::mutex> lk(m);
        ready.emplace(job.seq, std::move(obs));
        cv.notify_all();
      } catch (...) {
        std::lock_guard<std::mutex> lk(m);
        if (!error) error = std::current_exception();
        cv.notify_all();
      }
    }
  }

  void fusion_loop() {
    for (;;) {
      Observation obs;
      SteadyClock::time_point pushed;
      {
        std::unique_lock<std::mutex> lk(m);
        cv.wait(lk, [&] { return stop || ready.count(next_fuse) > 0; });
        if (stop) return;
        auto it = ready.find(next_fuse);
        obs = std::move(it->second);
        ready.erase(it);
        auto pt = pushed_at.find(obs.seq);
        pushed = pt->second;
        pushed_at.erase(pt);
      }
      try {
        fuse(std::move(obs), pushed);
      } catch (...) {
        std::lock_guard<std::mutex> lk(m);
        if (!error) error = std::current_exception();
        cv.notify_all();
      }
    }
  }

  // Threaded: false (the frame dropped and counted) when the stage's queue is full.
  template <typename Frame, typename Fn>
  bool try_push(std::deque<Job<Frame>>* q, Frame&& f, const Pose2& pose, Fn process) {
    if (o.mode == PipelineOptions::Mode::kSynchronous) {
      push(q, std::move(f), pose, process);
      return true;
    }
    {
      std::lock_guard<std::mutex> lk(m);
      rethrow_locked();
      if (static_cast<int>(q->size()) >= o.queue_capacity) {
        ++dropped;
        return false;
      }
    }
    push(q, std::move(f), pose, process);  // only this caller adds: it has room
    return true;
  }

  template <typename Frame, typename Fn>
  uint64_t push(std::deque<Job<Frame>>* q, Frame&& f, const Pose2& pose, Fn process) {
    const auto now = SteadyClock::now();
    if (o.mode == PipelineOptions::Mode::kSynchronous) {
      uint64_t seq;
      {
        std::lock_guard<std::mutex> lk(m);
        rethrow_locked();
        seq = next_seq++;
      }
      Job<Frame> job{seq, std::move(f), pose};
      Observation obs = process(job);
      obs.seq = seq;
      fuse(std::move(obs), now);
      return seq;
    }
    std::unique_lock<std::mutex> lk(m);
    cv.wait(lk, [&] { return error || static_cast<int>(q->size()) < o.queue_capacity; });
    rethrow_locked();
    const uint64_t seq = next_seq++;
    pushed_at[seq] = now;
    q->push_back(Job<Frame>{seq, std::move(f), pose});
    cv.notify_all();
    return seq;
  }
};

Pipeline::Pipeline(const PipelineOptions& o, const Vec2& world_size_m, const Vec2& origin)
    : impl_(std::make_unique<Impl>(o, world_size_m, origin)) {
  if (o.mode == PipelineOptions::Mode::kThreaded) {
    Impl* p = impl_.get();
    p->ta = std::thread([p] {
      p->stage_loop(&p->stereo_q, [p](const Job<StereoFrame>& j) {
        return process_stereo(j.frame, j.pose, p->o.stereo);
      });
    });
    p->tb = std::thread([p] {
      p->stage_loop(&p->laser_q, [p](const Job<LaserScan>& j) {
        return process_laser(j.frame, j.pose, p->o.laser);
      });
    });
    p->tc = std::thread([p] { p->fusion_loop(); });
  }
}

Pipeline::~Pipeline() {
  {
    std::lock_guard<std::mutex> lk(impl_->m);
    impl_->stop = true;
    impl_->cv.notify_all();
  }
  for (std::thread* t : {&impl_->ta, &impl_->tb, &impl_->tc}) {
    if (t->joinable()) t->join();
  }
}

uint64_t Pipeline::push(LaserScan scan, const Pose2& pose) {
  Impl* p = impl_.get();
  return p->push(&p->laser_q, std::move(scan), pose, [p](const Job<LaserScan>& j) {
    return process_laser(j.frame, j.pose, p->o.laser);
  });
}

uint64_t Pipeline::push(StereoFrame frame, const Pose2& pose) {
  Impl* p = impl_.get();
  return p->push(&p->stereo_q, std::move(frame), pose, [p](const Job<StereoFrame>& j) {
    return process_stereo(j.frame, j.pose, p->o.stereo);
  });
}

void Pipeline::wait() {
  std::unique_lock<std::mutex> lk(impl_->m);
  impl_->cv.wait(lk, [&] { return impl_->error || impl_->next_fuse == impl_->next_seq; });
  impl_->rethrow_locked();
}

std::shared_ptr<const GridMap> Pipeline::latest() const {
  std::lock_guard<std::mutex> lk(impl_->m);
  return impl_->latest;
}

std::vector<Track> Pipeline::moving(double t) const {
  std::shared_ptr<const ObstacleTracker> tr;
  {
    std::lock_guard<std::mutex> lk(impl_->m);
    tr = impl_->published_tracker;
  }
  return tr ? tr->moving(t) : std::vector<Track>{};
}

void Pipeline::reset_tracks() {
  std::lock_guard<std::mutex> lk(impl_->m);
  impl_->reset_tracks = true;
  impl_->published_tracker.reset();
}

bool Pipeline::try_push(LaserScan scan, const Pose2& pose) {
  Impl* p = impl_.get();
  return p->try_push(&p->laser_q, std::move(scan), pose, [p](const Job<LaserScan>& j) {
    return process_laser(j.frame, j.pose, p->o.laser);
  });
}

bool Pipeline::try_push(StereoFrame frame, const Pose2& pose) {
  Impl* p = impl_.get();
  return p->try_push(&p->stereo_q, std::move(frame), pose, [p](const Job<StereoFrame>& j) {
    return process_stereo(j.frame, j.pose, p->o.stereo);
  });
}

double Pipeline::latest_t() const {
  std::lock_guard<std::mutex> lk(impl_->m);
  return impl_->latest_t;
}

uint64_t Pipeline::dropped() const {
  std::lock_guard<std::mutex> lk(impl_->m);
  return impl_->dropped;
}

uint64_t Pipeline::fused() const {
  std::lock_guard<std::mutex> lk(impl_->m);
  return impl_->next_fuse;
}

std::vector<FrameTiming> Pipeline::timings() const {
  std::lock_guard<std::mutex> lk(impl_->m);
  return impl_->timings;
}

std::vector<double> Pipeline::pair_ms() const {
  std::lock_guard<std::mutex> lk(impl_->m);
  const auto& tm = impl_->timings;
  std::vector<double> out;
  // Frames are fused in push order; pair each stereo frame with a laser scan of the same time.
  std::map<long long, size_t> laser_at, stereo_at;
  for (size_t i = 0; i < tm.size(); ++i) {
    const long long key = std::llround(tm[i].t * 1000.0);
    (tm[i].source == Source::kLaser ? laser_at : stereo_at)[key] = i;
  }
  for (const auto& [key, si] : stereo_at) {
    auto it = laser_at.find(key);
    if (it == laser_at.end()) continue;
    const size_t li = it->second;
    const auto first = std::min(impl_->push_tp[li], impl_->push_tp[si]);
    const auto last = std::max(impl_->publish_tp[li], impl_->publish_tp[si]);
    out.push_back(ms_between(first, last));
  }
  return out;
}

const PipelineOptions& Pipeline::options() const {
  return impl_->o;
}

}  // namespace vcm::perception
