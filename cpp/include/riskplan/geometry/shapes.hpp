// Exact 2-D signed distances for the obstacle shapes of a scenario.
//
// Convention: positive outside the shape, zero on its boundary, negative inside
// (metres). All shapes are immutable once built; constructors validate their
// input and throw std::invalid_argument with the reason.
#pragma once

#include <Eigen/Core>
#include <string>
#include <variant>
#include <vector>

namespace riskplan::geometry {

using Vec2 = Eigen::Vector2d;

/// A disc with centre `center` (m) and radius `radius` (m, > 0).
class Circle {
 public:
  Circle(const Vec2& center, double radius);
  const Vec2& center() const { return center_; }
  double radius() const { return radius_; }
  /// Signed distance of point p (m); optional gradient d(sdf)/dp (unit vector).
  double signedDistance(const Vec2& p, Vec2* gradient = nullptr) const;

 private:
  Vec2 center_;
  double radius_;
};

/// A convex polygon. The constructor accepts either vertex order and stores
/// the vertices counter-clockwise. It rejects fewer than three vertices,
/// non-finite coordinates, repeated vertices, collinear consecutive vertices,
/// self-intersection and non-convexity.
class ConvexPolygon {
 public:
  explicit ConvexPolygon(std::vector<Vec2> vertices);
  /// Vertices, counter-clockwise, shape (n, 2) as a list.
  const std::vector<Vec2>& vertices() const { return vertices_; }
  /// Signed distance of point p (m). Outside: distance to the nearest edge
  /// segment; inside: max over edges of the signed distance to the edge's
  /// supporting line (exact for convex polygons). Optional gradient.
  double signedDistance(const Vec2& p, Vec2* gradient = nullptr) const;

 private:
  std::vector<Vec2> vertices_;
  std::vector<Vec2> outward_normals_;  // unit normal of edge i -> i+1
};

/// The validation rule the polygon constructor applies, exposed so that
/// callers can report problems before construction. Returns an empty string
/// when `vertices` form a valid convex polygon, else the reason.
std::string convexPolygonProblem(const std::vector<Vec2>& vertices);

using Shape = std::variant<Circle, ConvexPolygon>;

/// Is `a` exactly the same shape as `b` (the same kind; the same vertices in order, or centre and radius)?
bool sameShape(const Shape& a, const Shape& b);

/// Signed distance of a point to either shape (m).
double signedDistance(const Shape& shape, const Vec2& p, Vec2* gradient = nullptr);

/// A disc that contains a shape: centre (m) and radius (m). For a circle, the circle itself; for a polygon, the
/// centre of its vertices' bounding box and the largest vertex distance from it. So for every point p,
/// signedDistance(shape, p) >= |p - center| - radius: a cheap lower bound that lets a query skip far shapes.
struct BoundingDisc {
  Vec2 center;
  double radius;
};
BoundingDisc boundingDisc(const Shape& shape);

}  // namespace riskplan::geometry
