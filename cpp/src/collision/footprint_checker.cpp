#include "riskplan/collision/footprint_checker.hpp"

#include <fcl/broadphase/broadphase_dynamic_AABB_tree.h>
#include <fcl/broadphase/default_broadphase_callbacks.h>
#include <fcl/geometry/shape/convex.h>
#include <fcl/geometry/shape/cylinder.h>
#include <fcl/geometry/shape/sphere.h>
#include <fcl/narrowphase/collision.h>
#include <fcl/narrowphase/distance.h>

#include <stdexcept>
#include <string>

namespace riskplan::collision {
namespace {

using Obj = fcl::CollisionObjectd;

std::shared_ptr<fcl::CollisionGeometryd> prismFor(const geometry::Shape& shape, double half_height,
                                                  fcl::Vector3d* offset) {
  if (const auto* c = std::get_if<geometry::Circle>(&shape)) {
    *offset = fcl::Vector3d(c->center().x(), c->center().y(), 0.0);
    return std::make_shared<fcl::Cylinderd>(c->radius(), 2.0 * half_height);
  }
  const auto& poly = std::get<geometry::ConvexPolygon>(shape);
  const auto& v = poly.vertices();  // counter-clockwise
  const int n = static_cast<int>(v.size());
  auto verts = std::make_shared<std::vector<fcl::Vector3d>>();
  for (const auto& p : v) verts->emplace_back(p.x(), p.y(), -half_height);
  for (const auto& p : v) verts->emplace_back(p.x(), p.y(), half_height);
  auto faces = std::make_shared<std::vector<int>>();
  faces->push_back(n);  // top, counter-clockwise seen from above
  for (int i = 0; i < n; ++i) faces->push_back(n + i);
  faces->push_back(n);  // bottom, counter-clockwise seen from below
  for (int i = n - 1; i >= 0; --i) faces->push_back(i);
  for (int i = 0; i < n; ++i) {  // sides
    const int j = (i + 1) % n;
    faces->insert(faces->end(), {4, i, j, n + j, n + i});
  }
  *offset = fcl::Vector3d::Zero();
  return std::make_shared<fcl::Convexd>(verts, n + 2, faces);
}

}  // namespace

struct FootprintChecker::Impl {
  std::vector<std::unique_ptr<Obj>> obstacles;
  std::unique_ptr<fcl::DynamicAABBTreeCollisionManagerd> manager;
  std::shared_ptr<fcl::Sphered> rover_shape;
};

FootprintChecker::FootprintChecker(const risk::ObstacleField& field, const Eigen::Vector2d& workspace)
    : impl_(std::make_unique<Impl>()), robot_radius_(field.robotRadius()), workspace_(workspace) {
  if (!(workspace.allFinite() && workspace.minCoeff() > 2.0 * robot_radius_))
    throw std::invalid_argument("workspace extents must be finite and larger than the rover diameter");
  const double half_height = 2.0 * robot_radius_ + 1.0;
  impl_->manager = std::make_unique<fcl::DynamicAABBTreeCollisionManagerd>();
  for (const auto& obstacle : field.obstacles()) {
    fcl::Vector3d offset;
    auto geom = prismFor(obstacle.shape, half_height, &offset);
    fcl::Transform3d tf = fcl::Transform3d::Identity();
    tf.translation() = offset;
    impl_->obstacles.push_back(std::make_unique<Obj>(geom, tf));
    impl_->manager->registerObject(impl_->obstacles.back().get());
  }
  impl_->manager->setup();
  impl_->rover_shape = std::make_shared<fcl::Sphered>(robot_radius_);
}

FootprintChecker::~FootprintChecker() = default;

bool FootprintChecker::insideWorkspace(const Vec2& p) const {
  const double r = robot_radius_;
  return p.allFinite() && p.x() >= r && p.x() <= workspace_.x() - r && p.y() >= r && p.y() <= workspace_.y() - r;
}

bool FootprintChecker::inCollision(const Vec2& p) const {
  if (impl_->obstacles.empty()) return false;
  fcl::Transform3d tf = fcl::Transform3d::Identity();
  tf.translation() = fcl::Vector3d(p.x(), p.y(), 0.0);
  Obj rover(impl_->rover_shape, tf);
  fcl::DefaultCollisionData<double> data;
  impl_->manager->collide(&rover, &data, fcl::DefaultCollisionFunction<double>);
  return data.result.isCollision();
}

double FootprintChecker::fclDistance(std::size_t i, const Vec2& p) const {
  if (i >= impl_->obstacles.size())
    throw std::invalid_argument("fclDistance: obstacle index " + std::to_string(i) + " out of range (" +
                                std::to_string(impl_->obstacles.size()) + " obstacles)");
  fcl::Transform3d tf = fcl::Transform3d::Identity();
  tf.translation() = fcl::Vector3d(p.x(), p.y(), 0.0);
  Obj rover(impl_->rover_shape, tf);
  fcl::DistanceRequestd request;
  request.gjk_solver_type = fcl::GST_INDEP;
  fcl::DistanceResultd result;
  fcl::distance(&rover, impl_->obstacles[i].get(), request, result);
  return std::max(0.0, result.min_distance);
}

}  // namespace riskplan::collision
