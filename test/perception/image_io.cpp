#include "image_io.hpp"

#include <jpeglib.h>
#include <png.h>

#include <cstdio>
#include <memory>
#include <stdexcept>

namespace vcm::test {

GreyImage read_png_grey(const std::string& path) {
  png_image img{};
  img.version = PNG_IMAGE_VERSION;
  if (!png_image_begin_read_from_file(&img, path.c_str())) {
    throw std::runtime_error(path + ": cannot read PNG: " + img.message);
  }
  img.format = PNG_FORMAT_RGB;
  std::vector<uint8_t> rgb(PNG_IMAGE_SIZE(img));
  if (!png_image_finish_read(&img, nullptr, rgb.data(), 0, nullptr)) {
    png_image_free(&img);
    throw std::runtime_error(path + ": cannot decode PNG: " + img.message);
  }
  GreyImage g;
  g.width = static_cast<int>(img.width);
  g.height = static_cast<int>(img.height);
  g.px.resize(static_cast<size_t>(g.width) * g.height);
  for (size_t i = 0; i < g.px.size(); ++i) {
    g.px[i] = static_cast<uint8_t>((rgb[3 * i] + 2 * rgb[3 * i + 1] + rgb[3 * i + 2]) / 4);
  }
  return g;
}

GreyImage read_jpeg_grey(const std::string& path) {
  std::unique_ptr<FILE, int (*)(FILE*)> f(std::fopen(path.c_str(), "rb"), &std::fclose);
  if (!f) throw std::runtime_error(path + ": cannot open JPEG");
  jpeg_decompress_struct cinfo;
  jpeg_error_mgr jerr;
  cinfo.err = jpeg_std_error(&jerr);
  jerr.error_exit = [](j_common_ptr c) {
    char msg[JMSG_LENGTH_MAX];
    (*c->err->format_message)(c, msg);
    throw std::runtime_error(std::string("JPEG decode error: ") + msg);
  };
  jpeg_create_decompress(&cinfo);
  GreyImage g;
  try {
    jpeg_stdio_src(&cinfo, f.get());
    jpeg_read_header(&cinfo, TRUE);
    cinfo.out_color_space = JCS_RGB;
    jpeg_start_decompress(&cinfo);
    g.width = static_cast<int>(cinfo.output_width);
    g.height = static_cast<int>(cinfo.output_height);
    g.px.resize(static_cast<size_t>(g.width) * g.height);
    std::vector<uint8_t> row(static_cast<size_t>(g.width) * 3);
    while (cinfo.output_scanline < cinfo.output_height) {
      JSAMPROW rp = row.data();
      const int y = static_cast<int>(cinfo.output_scanline);
      jpeg_read_scanlines(&cinfo, &rp, 1);
      for (int x = 0; x < g.width; ++x) {
        const uint8_t* p = row.data() + 3 * x;
        g.px[static_cast<size_t>(y) * g.width + x] =
            static_cast<uint8_t>((p[0] + 2 * p[1] + p[2]) / 4);
      }
    }
    jpeg_finish_decompress(&cinfo);
  } catch (...) {
    jpeg_destroy_decompress(&cinfo);
    throw;
  }
  jpeg_destroy_decompress(&cinfo);
  return g;
}

}  // namespace vcm::test
