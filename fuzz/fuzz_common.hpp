// What the fuzz targets share: the abort on a broken promise, and scratch files for the loaders
// that take only a path (one folder per process, in memory where /dev/shm exists; removed at a
// normal exit, left behind by a crash or a -merge run).
#pragma once

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <string>

namespace vcm::fuzz {

/// Aborts (a finding) when a promise of the parser does not hold.
inline void require(bool ok, const char* what) {
  if (!ok) {
    std::fprintf(stderr, "fuzz: broken promise: %s\n", what);
    std::abort();
  }
}

/// Aborts on an exception of a type the parser does not promise.
[[noreturn]] inline void unexpected(const std::exception& e) {
  std::fprintf(stderr, "fuzz: undocumented exception: %s\n", e.what());
  std::abort();
}

/// This process's scratch folder.
inline const std::filesystem::path& scratch_dir() {
  static const std::filesystem::path dir = [] {
    namespace fs = std::filesystem;
    const fs::path base =
        fs::is_directory("/dev/shm") ? fs::path("/dev/shm") : fs::temp_directory_path();
    fs::path d = base / ("vcm-fuzz-" + std::to_string(::getpid()));
    fs::create_directories(d);
    std::atexit([] {
      std::error_code ec;
      fs::remove_all(scratch_dir(), ec);
    });
    return d;
  }();
  return dir;
}

/// Writes the bytes to scratch_dir()/name (name may hold folders) and returns its path.
inline std::string write_scratch(const std::string& name, const uint8_t* data, size_t n) {
  const std::filesystem::path p = scratch_dir() / name;
  std::filesystem::create_directories(p.parent_path());
  const std::string path = p.string();
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  f.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(n));
  f.close();
  require(static_cast<bool>(f), "the scratch file was written");
  return path;
}

inline std::string write_scratch(const std::string& name, const std::string& text) {
  return write_scratch(name, reinterpret_cast<const uint8_t*>(text.data()), text.size());
}

#ifdef VCM_FUZZ_CONFIG_DIR
/// Copies config/<rel> into the scratch folder at the same place, once per process, so that the
/// files a config names relative to itself (a calibration file) are found there.
inline void copy_config(const std::string& rel) {
  const std::filesystem::path to = scratch_dir() / rel;
  if (std::filesystem::exists(to)) return;
  std::filesystem::create_directories(to.parent_path());
  std::filesystem::copy_file(std::filesystem::path(VCM_FUZZ_CONFIG_DIR) / rel, to);
}
#endif

/// Options a loader accepted pass their own validate().
template <class Options>
void require_valid(const Options& o, const char* what) {
  try {
    o.validate();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fuzz: accepted %s fail validate(): %s\n", what, e.what());
    std::abort();
  }
}

}  // namespace vcm::fuzz
