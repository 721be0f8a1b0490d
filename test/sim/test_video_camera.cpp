#include "vcm/sim/video_camera.hpp"

#include <gtest/gtest.h>
#include <jpeglib.h>

#include <cmath>
#include <csetjmp>

#include "vcm/core/units.hpp"
#include "vcm/sim/simulator.hpp"
#include "vcm/sim/world.hpp"

namespace vcm::sim {
namespace {

WorldSpec scene() {
  WorldSpec w;
  w.size_m = Vec2(200.0, 200.0);
  w.circles.push_back({Vec2(40.0, 52.0), 1.5});
  w.polygons.push_back({{{60.0, 40.0}, {70.0, 40.0}, {70.0, 50.0}, {60.0, 50.0}}});
  return w;
}

PlantState at(double t, double x) {
  PlantState s;
  s.t = t;
  s.pose = Pose2{x, 50.0, 0.0};
  return s;
}

struct Decoded {
  int width = 0, height = 0, components = 0;
  std::vector<uint8_t> pixels;
};

struct Err {
  jpeg_error_mgr mgr;
  std::jmp_buf jump;
};

[[noreturn]] void on_error(j_common_ptr c) {
  std::longjmp(reinterpret_cast<Err*>(c->err)->jump, 1);
}

// Decodes with libjpeg (the reader, independent of the encoder's settings).
bool decode(const std::vector<uint8_t>& jpeg, Decoded* out) {
  jpeg_decompress_struct c{};
  Err e{};
  c.err = jpeg_std_error(&e.mgr);
  e.mgr.error_exit = on_error;
  if (setjmp(e.jump)) {
    jpeg_destroy_decompress(&c);
    return false;
  }
  jpeg_create_decompress(&c);
  jpeg_mem_src(&c, jpeg.data(), static_cast<unsigned long>(jpeg.size()));
  jpeg_read_header(&c, TRUE);
  jpeg_start_decompress(&c);
  out->width = static_cast<int>(c.output_width);
  out->height = static_cast<int>(c.output_height);
  out->components = c.output_components;
  out->pixels.resize(static_cast<size_t>(out->width) * out->height * out->components);
  while (c.output_scanline < c.output_height) {
    JSAMPROW row =
        out->pixels.data() + static_cast<size_t>(c.output_scanline) * out->width * out->components;
    jpeg_read_scanlines(&c, &row, 1);
  }
  jpeg_finish_decompress(&c);
  jpeg_destroy_decompress(&c);
  return true;
}

double psnr(const std::vector<uint8_t>& a, const std::vector<uint8_t>& b) {
  double se = 0.0;
  for (size_t i = 0; i < a.size(); ++i) se += (a[i] - b[i]) * (a[i] - b[i]);
  return 10.0 * std::log10(255.0 * 255.0 / (se / a.size()));
}

TEST(VideoCamera, FramesDecodeToTheRenderedImage) {
  const World w(scene());
  VideoCameraParams p;
  p.width = 320;
  p.height = 240;
  VideoCameraModel a(p, w, ObstacleHeights{}, Rng(5)), b(p, w, ObstacleHeights{}, Rng(5));
  const CompressedImage f = a.render(at(0.0, 20.0));
  const std::vector<uint8_t> raw = b.render_raw(at(0.0, 20.0));
  EXPECT_EQ(f.format, "jpeg");
  EXPECT_EQ(f.width, 320);
  EXPECT_EQ(f.height, 240);
  Decoded d;
  ASSERT_TRUE(decode(f.data, &d));
  EXPECT_EQ(d.width, 320);
  EXPECT_EQ(d.height, 240);
  EXPECT_EQ(d.components, 1);
  ASSERT_EQ(d.pixels.size(), raw.size());
  // Quality 75 on a noisy textured image: well above 30 dB; a wrong image is far below.
  EXPECT_GT(psnr(d.pixels, raw), 30.0);
  const std::vector<uint8_t> other = b.render_raw(at(0.1, 35.0));
  EXPECT_LT(psnr(d.pixels, other), 25.0);
  // Smaller than the raw image by far.
  EXPECT_LT(f.data.size(), raw.size() / 3);
}

TEST(VideoCamera, RateSequenceAndDeterminism) {
  const World w(scene());
  VideoCameraParams p;
  p.rate_hz = 10.0;
  p.width = 160;
  p.height = 120;
  VideoCameraModel a(p, w, ObstacleHeights{}, Rng(9)), b(p, w, ObstacleHeights{}, Rng(9));
  for (int k = 0; k <= 1000; ++k) {  // 1 s in 1 ms steps
    a.update(at(k * 0.001, 20.0 + k * 0.005));
    b.update(at(k * 0.001, 20.0 + k * 0.005));
  }
  std::vector<CompressedImage> fa, fb;
  a.drain(1.0, &fa);
  b.drain(1.0, &fb);
  ASSERT_EQ(fa.size(), 11u);  // t = 0, 0.1, ..., 1.0
  for (size_t i = 0; i < fa.size(); ++i) {
    EXPECT_EQ(fa[i].seq, i);
    EXPECT_NEAR(fa[i].t, 0.1 * i, 1e-9);
    EXPECT_EQ(fa[i].data, fb[i].data) << "frame " << i;
  }
}

TEST(VideoCamera, LatencyDelaysDelivery) {
  const World w(scene());
  VideoCameraParams p;
  p.width = 64;
  p.height = 48;
  p.latency_s = 0.15;
  VideoCameraModel a(p, w, ObstacleHeights{}, Rng(1));
  a.update(at(0.0, 20.0));
  std::vector<CompressedImage> out;
  a.drain(0.1, &out);
  EXPECT_TRUE(out.empty());
  a.drain(0.15, &out);
  EXPECT_EQ(out.size(), 1u);
}

// One tree 20 m straight ahead of the camera (vehicle at x = 20, camera 2 m ahead and 0.25 m left).
WorldSpec tree_ahead() {
  WorldSpec w;
  w.size_m = Vec2(200.0, 200.0);
  w.circles.push_back({Vec2(42.0, 50.25), 1.5});
  return w;
}

// The mean column of the pixels darker than the sky in the band of rows just above the horizon
// (sky only, but for the tree's top); NaN when there are none.
double tree_column(const std::vector<uint8_t>& img, int width, double cy) {
  double sum = 0.0;
  int n = 0;
  for (int v = static_cast<int>(cy) - 8; v < static_cast<int>(cy) - 1; ++v) {
    for (int u = 0; u < width; ++u) {
      if (img[static_cast<size_t>(v) * width + u] < 170) {
        sum += u;
        ++n;
      }
    }
  }
  return n > 20 ? sum / n : std::nan("");
}

TEST(VideoCamera, PanTurnsTheViewAboutTheVertical) {
  const World w(tree_ahead());
  VideoCameraParams p;
  p.width = 320;
  p.height = 240;
  VideoCameraModel cam(p, w, ObstacleHeights{}, Rng(3));
  const double fx = 0.5 * p.width / std::tan(0.5 * deg_to_rad(p.hfov_deg));
  const double cx = 0.5 * (p.width - 1), cy = p.horizon_row * p.height;
  const double ahead = tree_column(cam.render_raw(at(0.0, 20.0)), p.width, cy);
  EXPECT_NEAR(ahead, cx, 3.0);
  // Panned 30 degrees left, the tree is 30 degrees right of the optical axis.
  cam.set_head(deg_to_rad(30.0), 0.0);
  const double left30 = tree_column(cam.render_raw(at(0.0, 20.0)), p.width, cy);
  EXPECT_NEAR(left30, cx + fx * std::tan(deg_to_rad(30.0)), 4.0);
  cam.set_head(deg_to_rad(-30.0), 0.0);
  const double right30 = tree_column(cam.render_raw(at(0.0, 20.0)), p.width, cy);
  EXPECT_NEAR(right30, cx - fx * std::tan(deg_to_rad(30.0)), 4.0);
  // 60 degrees: beyond the half field of view (38.65 degrees), out of the frame.
  cam.set_head(deg_to_rad(60.0), 0.0);
  EXPECT_TRUE(std::isnan(tree_column(cam.render_raw(at(0.0, 20.0)), p.width, cy)));
}

TEST(VideoCamera, TiltShiftsTheHorizon) {
  WorldSpec open;
  open.size_m = Vec2(400.0, 400.0);
  const World w(open);
  VideoCameraParams p;
  p.width = 160;
  p.height = 240;
  p.noise_dn = 0.0;
  VideoCameraModel cam(p, w, ObstacleHeights{}, Rng(3));
  const double fy = 0.5 * p.width / std::tan(0.5 * deg_to_rad(p.hfov_deg));
  // The first row from the top that is not sky, in the middle column.
  auto horizon = [&](double tilt_deg) {
    cam.set_head(0.0, deg_to_rad(tilt_deg));
    const std::vector<uint8_t> img = cam.render_raw(at(0.0, 100.0));
    for (int v = 0; v < p.height; ++v) {
      if (img[static_cast<size_t>(v) * p.width + p.width / 2] != 200) return v;
    }
    return p.height;
  };
  const int level = horizon(0.0);
  ASSERT_LT(level, p.height);
  // Tilted up, the view rises: the horizon moves down the image by fy tan(tilt).
  EXPECT_NEAR(horizon(20.0) - level, fy * std::tan(deg_to_rad(20.0)), 1.5);
  EXPECT_NEAR(horizon(-10.0) - level, -fy * std::tan(deg_to_rad(10.0)), 1.5);
}

TEST(VideoCamera, TheSimulatorsVideoFollowsThePanTiltHead) {
  SimulatorOptions so;
  so.video_enabled = true;
  so.video.width = 320;
  so.video.height = 240;
  so.payloads_enabled = true;
  Simulator sim(tree_ahead(), vehicle_preset("tracked_15t"), so, Pose2{20.0, 50.0, 0.0});
  const double fx = 0.5 * so.video.width / std::tan(0.5 * deg_to_rad(so.video.hfov_deg));
  const double cx = 0.5 * (so.video.width - 1), cy = so.video.horizon_row * so.video.height;
  std::vector<CompressedImage> frames;
  sim.advance(0.05);
  sim.video()->drain(sim.now(), &frames);
  ASSERT_FALSE(frames.empty());
  Decoded d;
  ASSERT_TRUE(decode(frames.back().data, &d));
  EXPECT_NEAR(tree_column(d.pixels, d.width, cy), cx, 3.0);
  // 30 degrees left at 60 deg/s: there after 0.5 s and the lag's few time constants.
  std::string why;
  ASSERT_TRUE(sim.payloads()->command_pan_tilt(deg_to_rad(30.0), 0.0, deg_to_rad(60.0), &why))
      << why;
  frames.clear();
  sim.advance(0.25);
  sim.video()->drain(sim.now(), &frames);
  ASSERT_FALSE(frames.empty());
  ASSERT_TRUE(decode(frames.back().data, &d));
  const double halfway = tree_column(d.pixels, d.width, cy);  // about 12 deg at 0.2 s
  EXPECT_GT(halfway, cx + 20.0);
  EXPECT_LT(halfway, cx + fx * std::tan(deg_to_rad(30.0)) - 20.0);
  frames.clear();
  sim.advance(0.75);
  sim.video()->drain(sim.now(), &frames);
  ASSERT_FALSE(frames.empty());
  ASSERT_TRUE(decode(frames.back().data, &d));
  EXPECT_NEAR(sim.payloads()->head().pan, deg_to_rad(30.0), 1e-4);
  EXPECT_NEAR(tree_column(d.pixels, d.width, cy), cx + fx * std::tan(deg_to_rad(30.0)), 4.0);
}

TEST(VideoCamera, BadParametersAreNamed) {
  const World w(scene());
  VideoCameraParams p;
  p.jpeg_quality = 0;
  try {
    VideoCameraModel(p, w, ObstacleHeights{}, Rng(1));
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("VideoCameraParams.jpeg_quality"), std::string::npos);
  }
  EXPECT_THROW(encode_jpeg_grey(nullptr, 10, 10, 75), std::invalid_argument);
  const std::vector<uint8_t> img(100, 128);
  EXPECT_THROW(encode_jpeg_grey(img.data(), 10, 10, 101), std::invalid_argument);
  Decoded d;
  ASSERT_TRUE(decode(encode_jpeg_grey(img.data(), 10, 10, 90), &d));
  for (uint8_t v : d.pixels) EXPECT_NEAR(v, 128, 1);
}

}  // namespace
}  // namespace vcm::sim
