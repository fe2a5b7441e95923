#include "geometry/file_io.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <sstream>
#include <stdexcept>

#include <fcntl.h>
#include <unistd.h>

namespace scenic {

void WriteFileAtomically(const std::filesystem::path& path, std::string_view bytes) {
  const std::filesystem::path temporary = path.string() + ".tmp-" + std::to_string(::getpid());
  const int fd = ::open(temporary.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw std::runtime_error("cannot write " + temporary.string() + ": " + std::strerror(errno));
  std::size_t written = 0;
  while (written < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + written, bytes.size() - written);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const std::string reason = std::strerror(errno);
      ::close(fd);
      std::filesystem::remove(temporary);
      throw std::runtime_error("cannot write " + temporary.string() + ": " + reason);
    }
    written += std::size_t(n);
  }
  if (::fsync(fd) != 0 || ::close(fd) != 0) {
    const std::string reason = std::strerror(errno);
    std::filesystem::remove(temporary);
    throw std::runtime_error("cannot write " + temporary.string() + ": " + reason);
  }
  std::error_code error;
  std::filesystem::rename(temporary, path, error);
  if (error) {
    std::filesystem::remove(temporary);
    throw std::runtime_error("cannot rename " + temporary.string() + " to " + path.string() + ": " + error.message());
  }
}

void PlyPointSet::Check() const {
  if (!colors.empty() && colors.size() != points.size())
    throw std::invalid_argument("PlyPointSet: " + std::to_string(colors.size()) + " colours for " +
                                std::to_string(points.size()) + " points");
  for (const auto& [name, values] : scalars) {
    if (name.empty() || name.find_first_of(" \n") != std::string::npos)
      throw std::invalid_argument("PlyPointSet: bad property name '" + name + "'");
    if (values.size() != points.size())
      throw std::invalid_argument("PlyPointSet: property " + name + " has " + std::to_string(values.size()) +
                                  " values for " + std::to_string(points.size()) + " points");
  }
  for (const auto& e : edges)
    if (e[0] < 0 || e[1] < 0 || std::size_t(e[0]) >= points.size() || std::size_t(e[1]) >= points.size())
      throw std::invalid_argument("PlyPointSet: edge index out of range");
}

void SavePly(const PlyPointSet& set, const std::filesystem::path& path) {
  set.Check();
  std::ostringstream out;
  out << "ply\nformat binary_little_endian 1.0\ncomment written by scenic\nelement vertex " << set.points.size()
      << "\nproperty float x\nproperty float y\nproperty float z\n";
  if (!set.colors.empty()) out << "property uchar red\nproperty uchar green\nproperty uchar blue\n";
  for (const auto& scalar : set.scalars) out << "property float " << scalar.first << "\n";
  if (!set.edges.empty()) out << "element edge " << set.edges.size() << "\nproperty int vertex1\nproperty int vertex2\n";
  out << "end_header\n";
  auto put = [&out](const auto& value) { out.write(reinterpret_cast<const char*>(&value), sizeof(value)); };
  for (std::size_t i = 0; i < set.points.size(); ++i) {
    for (int k = 0; k < 3; ++k) put(float(set.points[i][k]));
    if (!set.colors.empty())
      for (std::uint8_t c : set.colors[i]) put(c);
    for (const auto& scalar : set.scalars) put(scalar.second[i]);
  }
  for (const auto& e : set.edges) {
    put(std::int32_t(e[0]));
    put(std::int32_t(e[1]));
  }
  WriteFileAtomically(path, out.str());
}

std::array<std::uint8_t, 3> RampColor(double value) {
  const double t = std::isfinite(value) ? std::clamp(value, 0.0, 1.0) : 1.0;
  // Piecewise linear through blue (0), cyan (0.25), green (0.5), yellow (0.75), red (1).
  static const double stops[5][3] = {{0, 0, 255}, {0, 255, 255}, {0, 255, 0}, {255, 255, 0}, {255, 0, 0}};
  const double x = t * 4;
  const int i = std::min(3, int(x));
  const double f = x - i;
  std::array<std::uint8_t, 3> c{};
  for (int k = 0; k < 3; ++k) c[std::size_t(k)] = std::uint8_t(std::lround(stops[i][k] + f * (stops[i + 1][k] - stops[i][k])));
  return c;
}

}  // namespace scenic
