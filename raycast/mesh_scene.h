// An Embree triangle scene over a mesh (the ground-truth scene of simulated cameras).
#pragma once

#include <cstdint>
#include <optional>

#include <Eigen/Core>

#include "geometry/mesh.h"
#include "raycast/embree_device.h"

namespace scenic {

// Thread safety: built in the constructor, then const queries from any number of threads.
class MeshScene {
 public:
  MeshScene(const EmbreeDevice& device, const TriangleMesh& mesh);
  RTCScene scene() const { return scene_.get(); }
  const TriangleMesh& mesh() const { return mesh_; }

  struct Hit {
    double t = 0;                 // ray parameter (distance in units of |direction|)
    Eigen::Vector3d normal;       // unit geometric normal, facing the ray origin
    std::uint32_t triangle = 0;
  };
  // First hit of origin + t direction for t in [t_near, t_far].
  std::optional<Hit> Intersect(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                               double t_near, double t_far) const;

 private:
  TriangleMesh mesh_;
  SceneHandle scene_;
};

}  // namespace scenic
