#include "vcm/sim/video_camera.hpp"

#include <gtest/gtest.h>
#include <jpeglib.h>

#include <cmath>
#include <csetjmp>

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
