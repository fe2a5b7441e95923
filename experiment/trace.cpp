#include "experiment/trace.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace scenic {

RayShares ShareOfRays(std::span<const RayResult> rays) {
  RayShares shares;
  if (rays.empty()) return shares;
  for (const RayResult& r : rays) {
    if (r.kind == HitKind::kFrontier) shares.unobserved += 1;
    else if (r.kind == HitKind::kOccupied) shares.occupied += 1;
    else shares.none += 1;
  }
  const double n = double(rays.size());
  shares.unobserved /= n;
  shares.occupied /= n;
  shares.none /= n;
  return shares;
}

double MedianHitDistance(std::span<const RayResult> rays, HitKind kind, const Eigen::Vector3d& origin, double resolution) {
  std::vector<double> distances;
  for (const RayResult& r : rays)
    if (r.kind == kind) distances.push_back((CentreAtResolution(resolution, UnpackKey(r.key)) - origin).norm());
  if (distances.empty()) return -1;
  const auto middle = distances.begin() + std::ptrdiff_t((distances.size() - 1) / 2);
  std::nth_element(distances.begin(), middle, distances.end());
  return *middle;
}

CostSummary SummariseCosts(std::span<const Particle> particles) {
  CostSummary summary;
  if (particles.empty()) return summary;
  std::vector<double> costs;
  costs.reserve(particles.size());
  for (const Particle& p : particles) costs.push_back(p.cost);
  std::sort(costs.begin(), costs.end());
  summary.best = costs.front();
  summary.median = costs[(costs.size() - 1) / 2];
  summary.worst = costs.back();
  return summary;
}

std::string CsvField(std::string text) {
  for (char& c : text)
    if (c == ',' || c == '\n' || c == '"') c = ';';
  return text;
}

namespace {

double YawDegrees(const Pose& pose) {
  const Eigen::Vector3d axis = pose.OpticalAxis();
  return std::atan2(axis.y(), axis.x()) * 180 / M_PI;
}

}  // namespace

std::string IterationCsvHeader() {
  return "planner,gamma,iteration,agent,pairs_before,smc_status,x,y,z,yaw_deg,has_goal,goal_x,goal_y,goal_z,goal_yaw_deg,"
         "goal_cost,best_cost,median_cost,worst_cost,from_kept,from_resampled,from_uniform,known_free_m3,reachable_m3,"
         "goal_rays_unobserved,goal_rays_occupied,goal_rays_none,goal_unobserved_depth_m,goal_distance_m,goal_shift_m,goal_turn_deg,goals_excluded,mode,role,"
         "plan,path_cost,predicted_covisible,move_m,move_deg,new_pairs,new_coverage\n";
}

std::string IterationCsvRow(const std::string& planner, double gamma, const AgentIterationTrace& t) {
  std::ostringstream row;
  row.precision(6);
  row << planner << ',' << gamma << ',' << t.iteration << ',' << t.agent << ',' << t.pairs_before << ',' << CsvField(t.smc_status)
      << ',' << t.pose.position.x() << ',' << t.pose.position.y() << ',' << t.pose.position.z() << ','
      << YawDegrees(t.pose) << ',' << t.has_goal << ',' << t.goal.position.x() << ',' << t.goal.position.y() << ','
      << t.goal.position.z() << ',' << YawDegrees(t.goal) << ',' << t.goal_cost << ',' << t.particles.best << ','
      << t.particles.median << ',' << t.particles.worst << ',' << t.from_kept << ',' << t.from_resampled << ','
      << t.from_uniform << ',' << t.known_free_m3 << ',' << t.reachable_m3 << ',' << t.goal_rays.unobserved << ','
      << t.goal_rays.occupied << ',' << t.goal_rays.none << ',' << t.goal_unobserved_depth << ',' << t.goal_distance << ',' << t.goal_shift << ','
      << t.goal_turn_deg << ',' << t.goals_excluded << ',' << CsvField(t.mode) << ',' << CsvField(t.role) << ',' << CsvField(t.plan) << ',' << t.path_cost << ',' << t.predicted_covisible << ',' << t.move_m
      << ',' << t.move_deg << ',' << t.new_pairs << ',' << t.new_coverage << '\n';
  return row.str();
}

}  // namespace scenic
