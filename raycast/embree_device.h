// RAII ownership of Embree 3 devices and scenes.
#pragma once

#include <memory>
#include <string>

#include <embree3/rtcore.h>

namespace scenic {

// An Embree device. Errors reported by Embree during construction throw std::runtime_error.
// Thread safety: an Embree device may be shared by scenes used from many threads.
class EmbreeDevice {
 public:
  // `config` is Embree's device configuration string (e.g. "isa=avx2"); empty for defaults.
  explicit EmbreeDevice(const std::string& config = "");
  ~EmbreeDevice();
  EmbreeDevice(const EmbreeDevice&) = delete;
  EmbreeDevice& operator=(const EmbreeDevice&) = delete;
  RTCDevice get() const { return device_; }

 private:
  RTCDevice device_ = nullptr;
};

// Owning handle of an RTCScene (released on destruction).
struct SceneDeleter {
  void operator()(RTCSceneTy* scene) const { rtcReleaseScene(scene); }
};
using SceneHandle = std::unique_ptr<RTCSceneTy, SceneDeleter>;

// Throws std::runtime_error naming `what` if the device has a pending error.
void ThrowOnEmbreeError(RTCDevice device, const char* what);

}  // namespace scenic
