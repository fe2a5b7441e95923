#include "raycast/visibility.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <mutex>
#include <random>
#include <stdexcept>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "geometry/option_check.h"

namespace scenic {
namespace {

// Whether `probe` (on a face with unit normal `normal`) is seen from `view`.
bool Sees(const MeshScene& scene, const Viewpoint& view, const Eigen::Vector3d& probe, const Eigen::Vector3d& normal,
          const VisibilityOptions& options) {
  const Eigen::Vector3d origin = probe + options.offset * normal;
  const Eigen::Vector3d to_camera = view.pose.position - origin;
  const double distance = to_camera.norm();
  if (distance <= options.offset || to_camera.dot(normal) <= 0) return false;  // back side
  if (view.omnidirectional) {
    if (distance > options.camera.far) return false;
  } else {
    const Eigen::Vector3d x = view.pose.WorldToCamera(probe);
    if (x.z() < options.camera.near || x.z() > options.camera.far) return false;
    const Eigen::Vector2d pixel = options.camera.Project(x);
    if (pixel.x() < -0.5 || pixel.y() < -0.5 || pixel.x() > options.camera.width - 0.5 ||
        pixel.y() > options.camera.height - 0.5)
      return false;
  }
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRay ray;
  ray.org_x = float(origin.x());
  ray.org_y = float(origin.y());
  ray.org_z = float(origin.z());
  const Eigen::Vector3d direction = to_camera / distance;
  ray.dir_x = float(direction.x());
  ray.dir_y = float(direction.y());
  ray.dir_z = float(direction.z());
  ray.tnear = 0;
  ray.tfar = float(distance);
  ray.time = 0;
  ray.mask = 0xffffffffu;
  ray.id = 0;
  ray.flags = 0;
  rtcOccluded1(scene.scene(), &context, &ray);
  return ray.tfar >= 0;  // Embree sets tfar to -inf when the ray is occluded
}

}  // namespace

void VisibilityOptions::Check() const {
  const OptionCheckFailure fail("VisibilityOptions");
  if (!(cell_size > 0) || !std::isfinite(cell_size)) fail("cell_size", cell_size, "must be finite and positive");
  if (!(offset > 0) || !std::isfinite(offset)) fail("offset", offset, "must be finite and positive");
  camera.Check();
}

namespace {

void CheckViewpoints(const std::vector<Viewpoint>& viewpoints) {
  for (std::size_t i = 0; i < viewpoints.size(); ++i)
    if (!viewpoints[i].pose.IsFinite())
      throw std::invalid_argument("visibility: viewpoint " + std::to_string(i) + " is not finite");
}

// The viewpoints on the front side of each triangle's plane, visited in a fixed shuffled order:
// neighbours along a trajectory see the same things, so a visible probe finds a viewpoint that
// sees it sooner in a mixed order (the result, an "any", does not depend on the order).
class FrontViewpoints {
 public:
  FrontViewpoints(const TriangleMesh& mesh, const std::vector<Viewpoint>& viewpoints) : mesh_(mesh) {
    for (const Viewpoint& v : viewpoints) order_.push_back(&v);
    std::shuffle(order_.begin(), order_.end(), std::mt19937_64(12345));
  }
  std::vector<const Viewpoint*> Of(std::uint32_t triangle, const Eigen::Vector3d& normal) const {
    std::vector<const Viewpoint*> front;
    if (normal.isZero()) return front;  // degenerate: no front side
    const Eigen::Vector3d corner = mesh_.Vertex(mesh_.triangles[triangle][0]);
    for (const Viewpoint* v : order_)
      if ((v->pose.position - corner).dot(normal) > 0) front.push_back(v);
    return front;
  }

 private:
  const TriangleMesh& mesh_;
  std::vector<const Viewpoint*> order_;
};

bool AnySees(const MeshScene& scene, const std::vector<const Viewpoint*>& front, const Eigen::Vector3d& probe,
             const Eigen::Vector3d& normal, const VisibilityOptions& options) {
  for (const Viewpoint* view : front)
    if (Sees(scene, *view, probe, normal, options)) return true;
  return false;
}

}  // namespace

SurfaceVisibility ComputeSurfaceVisibility(const MeshScene& scene, const std::vector<Viewpoint>& viewpoints,
                                           const VisibilityOptions& options) {
  options.Check();
  CheckViewpoints(viewpoints);
  auto cells = std::make_shared<const SurfaceCells>(scene.mesh(), options.cell_size);
  // What the evaluation needs outlives this call: the viewpoints are copied, each triangle's
  // front list is made once on first use.
  struct Shared {
    std::vector<Viewpoint> viewpoints;
    std::unique_ptr<FrontViewpoints> front_of;
    std::vector<std::once_flag> made;
    std::vector<std::vector<const Viewpoint*>> front;
  };
  auto shared = std::make_shared<Shared>();
  shared->viewpoints = viewpoints;
  shared->front_of = std::make_unique<FrontViewpoints>(cells->mesh(), shared->viewpoints);
  shared->made = std::vector<std::once_flag>(cells->triangle_count());
  shared->front.resize(cells->triangle_count());
  const SurfaceCells* c = cells.get();
  auto evaluate = [&scene, options, shared, c](std::size_t cell) {
    const std::uint32_t triangle = c->TriangleOf(cell);
    const Eigen::Vector3d normal = c->Normal(triangle);
    std::call_once(shared->made[triangle], [&] { shared->front[triangle] = shared->front_of->Of(triangle, normal); });
    const std::vector<const Viewpoint*>& front = shared->front[triangle];
    if (front.empty()) return false;
    const auto corners = c->Corners(cell);
    const Eigen::Vector3d centroid = (corners[0] + corners[1] + corners[2]) / 3.0;
    if (AnySees(scene, front, centroid, normal, options)) return true;
    for (const Eigen::Vector3d& corner : corners)
      if (AnySees(scene, front, corner + 0.1 * (centroid - corner), normal, options)) return true;
    return false;
  };
  return SurfaceVisibility(std::move(cells), evaluate);
}

std::vector<Eigen::Vector3d> VisibleSamples(const MeshScene& scene, const MeshSurface& surface,
                                            const std::vector<Viewpoint>& viewpoints,
                                            const std::vector<Eigen::Vector3d>& samples,
                                            const VisibilityOptions& options) {
  options.Check();
  CheckViewpoints(viewpoints);
  const TriangleMesh& mesh = scene.mesh();
  // Group the samples by the triangle they lie on (their closest surface point's).
  std::vector<std::uint32_t> triangle_of(samples.size());
  tbb::parallel_for(std::size_t(0), samples.size(), [&](std::size_t i) { triangle_of[i] = surface.ClosestPoint(samples[i]).triangle; });
  std::vector<std::vector<std::size_t>> on(mesh.triangles.size());
  for (std::size_t i = 0; i < samples.size(); ++i) on[triangle_of[i]].push_back(i);
  std::vector<std::uint8_t> seen(samples.size(), 0);
  const FrontViewpoints front_of(mesh, viewpoints);
  tbb::parallel_for(std::size_t(0), mesh.triangles.size(), [&](std::size_t t) {
    if (on[t].empty()) return;
    const auto& tri = mesh.triangles[t];
    const Eigen::Vector3d a = mesh.Vertex(tri[0]);
    const Eigen::Vector3d n = (mesh.Vertex(tri[1]) - a).cross(mesh.Vertex(tri[2]) - a);
    const Eigen::Vector3d normal = n.norm() > 0 ? Eigen::Vector3d(n.normalized()) : Eigen::Vector3d::Zero();
    const std::vector<const Viewpoint*> front = front_of.Of(std::uint32_t(t), normal);
    if (front.empty()) return;
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, on[t].size(), 64), [&](const tbb::blocked_range<std::size_t>& r) {
      for (std::size_t k = r.begin(); k != r.end(); ++k) {
        const std::size_t i = on[t][k];
        seen[i] = AnySees(scene, front, samples[i], normal, options) ? 1 : 0;
      }
    });
  });
  std::vector<Eigen::Vector3d> visible;
  for (std::size_t i = 0; i < samples.size(); ++i)
    if (seen[i]) visible.push_back(samples[i]);
  return visible;
}

}  // namespace scenic
