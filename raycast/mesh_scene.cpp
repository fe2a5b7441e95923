#include "raycast/mesh_scene.h"

#include <stdexcept>

namespace scenic {

MeshScene::MeshScene(const EmbreeDevice& device, const TriangleMesh& mesh) : mesh_(mesh) {
  mesh_.Check();
  scene_.reset(rtcNewScene(device.get()));
  RTCGeometry geometry = rtcNewGeometry(device.get(), RTC_GEOMETRY_TYPE_TRIANGLE);
  auto* vertices = static_cast<float*>(rtcSetNewGeometryBuffer(
      geometry, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), mesh_.vertices.size()));
  auto* indices = static_cast<unsigned*>(rtcSetNewGeometryBuffer(
      geometry, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), mesh_.triangles.size()));
  if (vertices == nullptr || indices == nullptr) {
    rtcReleaseGeometry(geometry);
    ThrowOnEmbreeError(device.get(), "rtcSetNewGeometryBuffer");
    throw std::runtime_error("Embree: cannot allocate mesh buffers");
  }
  for (std::size_t i = 0; i < mesh_.vertices.size(); ++i)
    for (int a = 0; a < 3; ++a) vertices[3 * i + std::size_t(a)] = mesh_.vertices[i](a);
  for (std::size_t i = 0; i < mesh_.triangles.size(); ++i)
    for (int a = 0; a < 3; ++a) indices[3 * i + std::size_t(a)] = mesh_.triangles[i][std::size_t(a)];
  rtcCommitGeometry(geometry);
  rtcAttachGeometry(scene_.get(), geometry);
  rtcReleaseGeometry(geometry);
  rtcSetSceneBuildQuality(scene_.get(), RTC_BUILD_QUALITY_HIGH);
  rtcCommitScene(scene_.get());
  ThrowOnEmbreeError(device.get(), "rtcCommitScene (mesh scene)");
}

std::optional<MeshScene::Hit> MeshScene::Intersect(const Eigen::Vector3d& origin,
                                                   const Eigen::Vector3d& direction, double t_near,
                                                   double t_far) const {
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRayHit rh;
  rh.ray.org_x = float(origin.x());
  rh.ray.org_y = float(origin.y());
  rh.ray.org_z = float(origin.z());
  rh.ray.dir_x = float(direction.x());
  rh.ray.dir_y = float(direction.y());
  rh.ray.dir_z = float(direction.z());
  rh.ray.tnear = float(t_near);
  rh.ray.tfar = float(t_far);
  rh.ray.time = 0;
  rh.ray.mask = 0xffffffffu;
  rh.ray.id = 0;
  rh.ray.flags = 0;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(scene_.get(), &context, &rh);
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return std::nullopt;
  Hit hit;
  hit.t = rh.ray.tfar;
  hit.triangle = rh.hit.primID;
  hit.normal = Eigen::Vector3d(rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z).normalized();
  if (hit.normal.dot(direction) > 0) hit.normal = -hit.normal;
  return hit;
}

}  // namespace scenic
