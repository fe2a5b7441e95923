// The image type of recon/: the core stays free of OpenCV types at its interface.
#pragma once

#include <cstdint>
#include <vector>

namespace scenic {

// An 8-bit grayscale image, row-major.
struct GrayImage {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> pixels;
  std::uint8_t At(int u, int v) const { return pixels[std::size_t(v) * std::size_t(width) + std::size_t(u)]; }
};

}  // namespace scenic
