#include "vcm/sim/video_camera.hpp"

#include <jpeglib.h>

#include <cmath>
#include <csetjmp>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>
#include <string>

#include "vcm/core/units.hpp"
#include "vcm/core/validate.hpp"

namespace vcm::sim {
namespace {

StereoCameraParams camera_params(const VideoCameraParams& v) {
  StereoCameraParams c;
  c.rate_hz = v.rate_hz;
  c.width = v.width;
  c.height = v.height;
  c.fx = c.fy = 0.5 * v.width / std::tan(0.5 * deg_to_rad(v.hfov_deg));
  c.cx = 0.5 * (v.width - 1);
  c.cy = v.horizon_row * v.height;
  c.mount_x_m = v.mount_x_m;
  c.mount_y_m = v.mount_y_m;
  c.mount_z_m = v.mount_z_m;
  c.max_range_m = v.max_range_m;
  c.noise_dn = v.noise_dn;
  c.latency_s = v.latency_s;
  return c;
}

// libjpeg reports errors through a callback that must not return; it jumps back to the encoder
// call with the message (no C++ object lives in the frames it jumps over).
struct JpegError {
  jpeg_error_mgr mgr;
  std::jmp_buf jump;
  char message[JMSG_LENGTH_MAX];
};

[[noreturn]] void jpeg_jump(j_common_ptr cinfo) {
  JpegError* e = reinterpret_cast<JpegError*>(cinfo->err);
  (*cinfo->err->format_message)(cinfo, e->message);
  std::longjmp(e->jump, 1);
}

}  // namespace

void VideoCameraParams::validate() const {
  const check::Fields f("VideoCameraParams");
  f.require(check::positive(rate_hz) && rate_hz <= 60.0, "rate_hz", "must be in (0, 60]");
  f.require(width >= 16 && width <= 4096, "width", "must be in [16, 4096]");
  f.require(height >= 16 && height <= 4096, "height", "must be in [16, 4096]");
  f.require(check::in_range(hfov_deg, 10.0, 150.0), "hfov_deg", "must be in [10, 150]");
  f.require(check::fraction(horizon_row), "horizon_row", "must be in [0, 1]");
  f.require(jpeg_quality >= 1 && jpeg_quality <= 100, "jpeg_quality", "must be in [1, 100]");
  f.require(check::nonnegative(noise_dn), "noise_dn", "must be >= 0");
  f.require(check::nonnegative(latency_s), "latency_s", "must be >= 0");
  f.require(check::finite(mount_x_m) && check::finite(mount_y_m), "mount_x_m", "must be finite");
  f.require(check::positive(mount_z_m), "mount_z_m", "must be > 0");
  f.require(check::positive(max_range_m), "max_range_m", "must be > 0");
}

std::vector<uint8_t> encode_jpeg_grey(const uint8_t* pixels, int width, int height, int quality) {
  if (!pixels || width < 1 || height < 1 || width > 65500 || height > 65500) {
    throw std::invalid_argument("encode_jpeg_grey: no pixels or a size outside [1, 65500]");
  }
  if (quality < 1 || quality > 100) {
    throw std::invalid_argument("encode_jpeg_grey: quality " + std::to_string(quality) +
                                " outside [1, 100]");
  }
  // Our own buffer, large enough for any baseline grey JPEG of this size, so that libjpeg never
  // reallocates it: nothing of libjpeg's to free, on success or after an error.
  const size_t bound = 2 * static_cast<size_t>(width) * static_cast<size_t>(height) + 65536;
  std::vector<uint8_t> storage(bound);
  jpeg_compress_struct cinfo{};
  JpegError jerr{};
  cinfo.err = jpeg_std_error(&jerr.mgr);
  jerr.mgr.error_exit = jpeg_jump;
  unsigned char* buf = storage.data();
  unsigned long len = static_cast<unsigned long>(bound);
  if (setjmp(jerr.jump) != 0) {
    jpeg_destroy_compress(&cinfo);
    throw std::runtime_error(std::string("JPEG encoder: ") + jerr.message);
  }
  {
    jpeg_create_compress(&cinfo);
    jpeg_mem_dest(&cinfo, &buf, &len);
    cinfo.image_width = static_cast<JDIMENSION>(width);
    cinfo.image_height = static_cast<JDIMENSION>(height);
    cinfo.input_components = 1;
    cinfo.in_color_space = JCS_GRAYSCALE;
    jpeg_set_defaults(&cinfo);
    jpeg_set_quality(&cinfo, quality, TRUE);
    jpeg_start_compress(&cinfo, TRUE);
    while (cinfo.next_scanline < cinfo.image_height) {
      JSAMPROW row = const_cast<JSAMPROW>(pixels + static_cast<size_t>(cinfo.next_scanline) *
                                                       static_cast<size_t>(width));
      jpeg_write_scanlines(&cinfo, &row, 1);
    }
    jpeg_finish_compress(&cinfo);
  }
  jpeg_destroy_compress(&cinfo);
  if (buf != storage.data()) {  // cannot happen within the bound; copy and free if it did
    std::vector<uint8_t> out(buf, buf + len);
    std::free(buf);
    return out;
  }
  storage.resize(len);
  return storage;
}

VideoCameraModel::VideoCameraModel(const VideoCameraParams& p, const World& world,
                                   const ObstacleHeights& heights, Rng rng)
    : p_((p.validate(), p)), camera_(camera_params(p), world, heights, rng), clock_(p.rate_hz) {}

CompressedImage VideoCameraModel::render(const PlantState& s) {
  const std::vector<uint8_t> img = camera_.render_left(s, pan_, tilt_);
  CompressedImage f;
  f.t = s.t;
  f.seq = seq_++;
  f.format = "jpeg";
  f.width = p_.width;
  f.height = p_.height;
  f.data = encode_jpeg_grey(img.data(), p_.width, p_.height, p_.jpeg_quality);
  return f;
}

void VideoCameraModel::update(const PlantState& s) {
  if (!clock_.due(s.t)) return;
  queue_.push_back(render(s));
}

void VideoCameraModel::drain(double t, std::vector<CompressedImage>* out) {
  while (!queue_.empty() && queue_.front().t + p_.latency_s <= t + SampleClock::kTolerance) {
    out->push_back(std::move(queue_.front()));
    queue_.pop_front();
  }
}

}  // namespace vcm::sim
