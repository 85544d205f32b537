#include "image_codecs.h"

#include <dlfcn.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <stdexcept>

namespace phongfit {

namespace fs = std::filesystem;

namespace {

const ImageCodecs* Load() {
  std::vector<std::string> tried;
  std::vector<fs::path> candidates;
  if (const char* path = std::getenv("PHONGFIT_CODECS")) candidates.emplace_back(path);
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) candidates.push_back(exe.parent_path() / PHONGFIT_CODECS_FILE_NAME);
  candidates.emplace_back(PHONGFIT_CODECS_BUILD_PATH);
  candidates.emplace_back(PHONGFIT_CODECS_INSTALL_PATH);
  for (const fs::path& candidate : candidates) {
    if (!fs::exists(candidate, ec)) {
      tried.push_back(candidate.string() + " (absent)");
      continue;
    }
    // RTLD_LOCAL: OpenCV's many libraries stay out of the global symbol namespace.
    void* module = ::dlopen(candidate.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (module == nullptr) {
      tried.push_back(candidate.string() + " (" + ::dlerror() + ")");
      continue;
    }
    using Entry = const ImageCodecs* (*)();
    const auto entry = reinterpret_cast<Entry>(::dlsym(module, kImageCodecsSymbol));
    if (entry != nullptr) return entry();
    tried.push_back(candidate.string() + " (no " + kImageCodecsSymbol + ")");
  }
  std::string message = "cannot load the image codecs module (PNG, JPEG, TIFF); tried:";
  for (const std::string& t : tried) message += " " + t + ";";
  throw std::runtime_error(message + " set PHONGFIT_CODECS to its path");
}

}  // namespace

const ImageCodecs& LoadImageCodecs() {
  static const ImageCodecs* codecs = Load();  // once; a failure throws again on the next call
  return *codecs;
}

}  // namespace phongfit
