#include "raycast/embree_device.h"

#include <stdexcept>

namespace scenic {

EmbreeDevice::EmbreeDevice(const std::string& config) {
  device_ = rtcNewDevice(config.empty() ? nullptr : config.c_str());
  if (device_ == nullptr) {
    throw std::runtime_error("Embree: cannot create a device (config \"" + config + "\"): " +
                             std::to_string(int(rtcGetDeviceError(nullptr))));
  }
}

EmbreeDevice::~EmbreeDevice() { rtcReleaseDevice(device_); }

void ThrowOnEmbreeError(RTCDevice device, const char* what) {
  const RTCError error = rtcGetDeviceError(device);
  if (error != RTC_ERROR_NONE) {
    throw std::runtime_error(std::string("Embree error ") + std::to_string(int(error)) + " in " + what);
  }
}

}  // namespace scenic
