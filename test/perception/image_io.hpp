// Test-only image readers (libpng, libjpeg): 8-bit grey images, row-major, top row first.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace vcm::test {

struct GreyImage {
  int width = 0;
  int height = 0;
  std::vector<uint8_t> px;
};

/// PNG (grey or RGB(A), 8 bit; RGB is converted with (r + 2g + b) / 4). Throws
/// std::runtime_error when the file cannot be read.
GreyImage read_png_grey(const std::string& path);
/// JPEG (grey or RGB), converted likewise. Throws std::runtime_error.
GreyImage read_jpeg_grey(const std::string& path);

}  // namespace vcm::test
