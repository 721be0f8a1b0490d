#include "vcm/perception/tracker.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <utility>

#include "vcm/core/units.hpp"
#include "vcm/core/validate.hpp"
#include "vcm/perception/point_clouds.hpp"

namespace vcm::perception {

void TrackerOptions::validate() const {
  // The messages are "TrackerOptions.field must be ...", not check::Fields' "Type.field: ...".
  auto positive = [](const char* f, double v) {
    if (!check::positive(v)) {
      throw std::invalid_argument(std::string("TrackerOptions.") + f + " must be > 0, got " +
                                  std::to_string(v));
    }
  };
  positive("cluster_tolerance_m", cluster_tolerance_m);
  positive("max_radius_m", max_radius_m);
  if (!(min_aspect >= 0.0 && min_aspect < 1.0)) {
    throw std::invalid_argument("TrackerOptions.min_aspect must be in [0, 1)");
  }
  positive("gate_m", gate_m);
  positive("accel_noise_mps2", accel_noise_mps2);
  positive("position_sigma_m", position_sigma_m);
  positive("max_age_s", max_age_s);
  if (!check::nonnegative(min_speed_mps)) {
    throw std::invalid_argument("TrackerOptions.min_speed_mps must be >= 0");
  }
  if (min_points < 1) throw std::invalid_argument("TrackerOptions.min_points must be >= 1");
  if (min_hits < 1) throw std::invalid_argument("TrackerOptions.min_hits must be >= 1");
}

ObstacleTracker::ObstacleTracker(const TrackerOptions& o) : o_(o) {
  o_.validate();
}

namespace {

struct Cluster {
  Vec2 centre = Vec2::Zero();
  double radius = 0.0;
};

std::vector<Cluster> cluster(const Observation& obs, const TrackerOptions& o) {
  std::vector<Eigen::Vector3f> pts;
  for (const ClassifiedPoint& p : obs.points) {
    if (p.cls == PointClass::kObstacle && std::isfinite(p.x) && std::isfinite(p.y)) {
      pts.emplace_back(p.x, p.y, 0.0f);
    }
  }
  std::vector<Cluster> out;
  if (pts.size() < static_cast<size_t>(o.min_points)) return out;
  for (const std::vector<int>& idx :
       euclidean_clusters(pts, o.cluster_tolerance_m, o.min_points, static_cast<int>(pts.size()))) {
    Vec2 c = Vec2::Zero();
    for (int i : idx) c += pts[i].head<2>().cast<double>();
    c /= static_cast<double>(idx.size());
    double rc = 0.0;
    for (int i : idx) rc = std::max(rc, (pts[i].head<2>().cast<double>() - c).norm());
    // The near side only: move the centroid away from the sensor (see the header).
    const double r = rc / 1.19;
    if (r > o.max_radius_m) continue;
    // Wall-like (a partial view of a long face slides along it as the view changes): the
    // spread across the cluster's main axis below min_aspect of the spread along it.
    Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
    for (int i : idx) {
      const Vec2 e = pts[i].head<2>().cast<double>() - c;
      cov += e * e.transpose();
    }
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(cov);
    const double lmin = std::max(0.0, es.eigenvalues()(0)), lmax = es.eigenvalues()(1);
    if (lmax > 0.0 && std::sqrt(lmin / lmax) < o.min_aspect) continue;
    const Vec2 away = c - obs.sensor_xy;
    Cluster cl;
    cl.radius = r;
    cl.centre = away.norm() > 1e-6 ? Vec2(c + (2.0 * r / kPi) * away.normalized()) : c;
    out.push_back(cl);
  }
  // euclidean_clusters orders by size; order by position so that ties resolve the same way
  // whatever the point order.
  std::sort(out.begin(), out.end(), [](const Cluster& a, const Cluster& b) {
    return a.centre.x() != b.centre.x() ? a.centre.x() < b.centre.x() : a.centre.y() < b.centre.y();
  });
  return out;
}

Eigen::Matrix4d transition(double dt) {
  Eigen::Matrix4d f = Eigen::Matrix4d::Identity();
  f(0, 2) = f(1, 3) = dt;
  return f;
}

Eigen::Matrix4d process_noise(double dt, double q) {
  // White acceleration of spectral density q^2 on each axis.
  Eigen::Matrix4d m = Eigen::Matrix4d::Zero();
  const double q2 = q * q;
  for (int a = 0; a < 2; ++a) {
    m(a, a) = q2 * dt * dt * dt / 3.0;
    m(a, a + 2) = m(a + 2, a) = q2 * dt * dt / 2.0;
    m(a + 2, a + 2) = q2 * dt;
  }
  return m;
}

double speed_sigma(const Vec2& v, const Eigen::Matrix4d& p) {
  const double s = v.norm();
  if (s < 1e-9) return std::sqrt(0.5 * (p(2, 2) + p(3, 3)));
  const Vec2 u = v / s;
  return std::sqrt(std::max(0.0, u.dot(p.block<2, 2>(2, 2) * u)));
}

}  // namespace

void ObstacleTracker::update(const Observation& obs) {
  if (obs.source != Source::kLaser || !std::isfinite(obs.t) || obs.t < last_t_) return;
  last_t_ = obs.t;
  const std::vector<Cluster> clusters = cluster(obs, o_);
  // Predict every track to the observation's time.
  for (size_t i = 0; i < tracks_.size(); ++i) {
    Track& tr = tracks_[i];
    const double dt = obs.t - tr.t;
    if (dt <= 0.0) continue;
    const Eigen::Matrix4d f = transition(dt);
    Eigen::Vector4d x(tr.position.x(), tr.position.y(), tr.velocity.x(), tr.velocity.y());
    x = f * x;
    covs_[i] = f * covs_[i] * f.transpose() + process_noise(dt, o_.accel_noise_mps2);
    tr.position = x.head<2>();
    tr.velocity = x.tail<2>();
    tr.t = obs.t;
  }
  // Greedy association, nearest pairs first.
  std::vector<std::pair<double, std::pair<size_t, size_t>>> pairs;
  for (size_t i = 0; i < tracks_.size(); ++i) {
    for (size_t j = 0; j < clusters.size(); ++j) {
      const double d = (tracks_[i].position - clusters[j].centre).norm();
      if (d <= o_.gate_m) pairs.push_back({d, {i, j}});
    }
  }
  std::sort(pairs.begin(), pairs.end());
  std::vector<bool> t_used(tracks_.size(), false), c_used(clusters.size(), false);
  const double r = o_.position_sigma_m * o_.position_sigma_m;
  for (const auto& [d, ij] : pairs) {
    const auto [i, j] = ij;
    if (t_used[i] || c_used[j]) continue;
    t_used[i] = c_used[j] = true;
    Track& tr = tracks_[i];
    Eigen::Matrix4d& p = covs_[i];
    const Eigen::Matrix2d s = p.block<2, 2>(0, 0) + r * Eigen::Matrix2d::Identity();
    const Eigen::Matrix<double, 4, 2> k = p.block<4, 2>(0, 0) * s.inverse();
    const Vec2 innov = clusters[j].centre - tr.position;
    Eigen::Vector4d x(tr.position.x(), tr.position.y(), tr.velocity.x(), tr.velocity.y());
    x += k * innov;
    Eigen::Matrix<double, 2, 4> h = Eigen::Matrix<double, 2, 4>::Zero();
    h(0, 0) = h(1, 1) = 1.0;
    const Eigen::Matrix4d ikh = Eigen::Matrix4d::Identity() - k * h;
    p = ikh * p * ikh.transpose() + r * k * k.transpose();
    p = 0.5 * (p + p.transpose()).eval();
    tr.position = x.head<2>();
    tr.velocity = x.tail<2>();
    tr.radius_m = clusters[j].radius;
    tr.speed_sigma_mps = speed_sigma(tr.velocity, p);
    ++tr.hits;
  }
  // Drop tracks not updated for max_age_s.
  std::vector<Track> kept;
  std::vector<Eigen::Matrix4d> kept_cov;
  for (size_t i = 0; i < tracks_.size(); ++i) {
    if (t_used[i]) tracks_[i].updated_t = obs.t;
    if (obs.t - tracks_[i].updated_t > o_.max_age_s) continue;
    kept.push_back(tracks_[i]);
    kept_cov.push_back(covs_[i]);
  }
  tracks_ = std::move(kept);
  covs_ = std::move(kept_cov);
  // New tracks for the clusters left over: at rest, with a speed prior of 3 m/s 1-sigma.
  for (size_t j = 0; j < clusters.size(); ++j) {
    if (c_used[j]) continue;
    Track tr;
    tr.id = next_id_++;
    tr.t = obs.t;
    tr.position = clusters[j].centre;
    tr.updated_t = obs.t;
    tr.radius_m = clusters[j].radius;
    tr.hits = 1;
    Eigen::Matrix4d p = Eigen::Matrix4d::Zero();
    p(0, 0) = p(1, 1) = r;
    p(2, 2) = p(3, 3) = 9.0;
    tr.speed_sigma_mps = 3.0;
    tracks_.push_back(tr);
    covs_.push_back(p);
  }
}

void ObstacleTracker::reset() {
  tracks_.clear();
  covs_.clear();
  last_t_ = -1e300;
}

std::vector<Track> ObstacleTracker::moving(double t) const {
  std::vector<Track> out;
  for (const Track& tr : tracks_) {
    if (tr.hits < o_.min_hits || t - tr.updated_t > o_.max_age_s) continue;
    const double speed = tr.velocity.norm();
    if (speed < o_.min_speed_mps || speed < 2.0 * tr.speed_sigma_mps) continue;
    Track p = tr;
    const double dt = std::max(0.0, t - tr.t);
    p.position += dt * tr.velocity;
    p.t = t;
    out.push_back(p);
  }
  return out;
}

}  // namespace vcm::perception
