// PCD point clouds (ascii, binary, binary_compressed) as perception reads them. Checks: only
// std::runtime_error on a bad file; the points kept without NaNs are finite, one rgba per point;
// the grey image has width x height pixels.
#include <cmath>
#include <exception>
#include <stdexcept>
#include <vector>

#include "fuzz_common.hpp"
#include "vcm/perception/point_clouds.hpp"

using vcm::fuzz::require;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = vcm::fuzz::write_scratch("cloud.pcd", data, size);
  try {
    std::vector<uint32_t> rgba;
    const auto pts = vcm::perception::load_pcd_xyz(path, true, &rgba);
    require(rgba.size() == pts.size(), "one rgba per point");
    for (const auto& p : pts) require(p.allFinite(), "points kept without NaNs are finite");
    const auto all = vcm::perception::load_pcd_xyz(path, false);
    require(all.size() >= pts.size(), "dropping NaNs keeps no more points");
  } catch (const std::runtime_error&) {
  } catch (const std::exception& e) {
    vcm::fuzz::unexpected(e);
  }
  try {
    int w = -1, h = -1;
    const auto grey = vcm::perception::load_pcd_grey_image(path, &w, &h);
    require(w >= 0 && h >= 0 && grey.size() == static_cast<size_t>(w) * static_cast<size_t>(h),
            "the grey image has width x height pixels");
  } catch (const std::runtime_error&) {
  } catch (const std::exception& e) {
    vcm::fuzz::unexpected(e);
  }
  return 0;
}
