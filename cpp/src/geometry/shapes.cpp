#include "riskplan/geometry/shapes.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace riskplan::geometry {
namespace {

double cross(const Vec2& a, const Vec2& b) { return a.x() * b.y() - a.y() * b.x(); }

// Orientation of the triple (a, b, c): > 0 counter-clockwise.
double orient(const Vec2& a, const Vec2& b, const Vec2& c) { return cross(b - a, c - a); }

bool onSegment(const Vec2& a, const Vec2& b, const Vec2& p) {
  return std::min(a.x(), b.x()) <= p.x() && p.x() <= std::max(a.x(), b.x()) &&
         std::min(a.y(), b.y()) <= p.y() && p.y() <= std::max(a.y(), b.y());
}

bool segmentsIntersect(const Vec2& a, const Vec2& b, const Vec2& c, const Vec2& d) {
  const double o1 = orient(a, b, c), o2 = orient(a, b, d);
  const double o3 = orient(c, d, a), o4 = orient(c, d, b);
  if (((o1 > 0 && o2 < 0) || (o1 < 0 && o2 > 0)) && ((o3 > 0 && o4 < 0) || (o3 < 0 && o4 > 0)))
    return true;
  return (o1 == 0 && onSegment(a, b, c)) || (o2 == 0 && onSegment(a, b, d)) ||
         (o3 == 0 && onSegment(c, d, a)) || (o4 == 0 && onSegment(c, d, b));
}

// Relative tolerance for "collinear" and "repeated": scale of the polygon.
double polygonScale(const std::vector<Vec2>& v) {
  double s = 0.0;
  for (const auto& p : v) s = std::max(s, p.cwiseAbs().maxCoeff());
  return std::max(s, 1.0);
}

}  // namespace

Circle::Circle(const Vec2& center, double radius) : center_(center), radius_(radius) {
  if (!center.allFinite()) throw std::invalid_argument("circle centre must be finite");
  if (!(std::isfinite(radius) && radius > 0.0))
    throw std::invalid_argument("circle radius must be finite and > 0, got " + std::to_string(radius));
}

double Circle::signedDistance(const Vec2& p, Vec2* gradient) const {
  const Vec2 delta = p - center_;
  const double n = delta.norm();
  if (gradient) *gradient = n > 0.0 ? Vec2(delta / n) : Vec2(1.0, 0.0);
  return n - radius_;
}

std::string convexPolygonProblem(const std::vector<Vec2>& v) {
  const std::size_t n = v.size();
  if (n < 3) return "a polygon needs at least 3 vertices, got " + std::to_string(n);
  for (std::size_t i = 0; i < n; ++i)
    if (!v[i].allFinite()) return "vertex " + std::to_string(i) + " is not finite";
  const double tol = 1e-12 * polygonScale(v) * polygonScale(v);
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = i + 1; j < n; ++j)
      if ((v[i] - v[j]).norm() <= 1e-12 * polygonScale(v))
        return "degenerate: vertices " + std::to_string(i) + " and " + std::to_string(j) + " repeat";
  for (std::size_t i = 0; i < n; ++i) {
    const Vec2& a = v[i];
    const Vec2& b = v[(i + 1) % n];
    const Vec2& c = v[(i + 2) % n];
    if (std::abs(orient(a, b, c)) <= tol)
      return "degenerate: vertices " + std::to_string(i) + ", " + std::to_string((i + 1) % n) +
             " and " + std::to_string((i + 2) % n) + " are collinear";
  }
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = i + 1; j < n; ++j) {
      if (j == i + 1 || (i == 0 && j == n - 1)) continue;  // adjacent edges share a vertex
      if (segmentsIntersect(v[i], v[(i + 1) % n], v[j], v[(j + 1) % n]))
        return "self-intersecting: edges " + std::to_string(i) + " and " + std::to_string(j) + " cross";
    }
  int sign = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double o = orient(v[i], v[(i + 1) % n], v[(i + 2) % n]);
    const int s = o > 0 ? 1 : -1;
    if (sign == 0) sign = s;
    if (s != sign) return "non-convex at vertex " + std::to_string((i + 1) % n);
  }
  return "";
}

ConvexPolygon::ConvexPolygon(std::vector<Vec2> vertices) : vertices_(std::move(vertices)) {
  const std::string problem = convexPolygonProblem(vertices_);
  if (!problem.empty()) throw std::invalid_argument("polygon: " + problem);
  double area2 = 0.0;
  for (std::size_t i = 0; i < vertices_.size(); ++i)
    area2 += cross(vertices_[i], vertices_[(i + 1) % vertices_.size()]);
  if (area2 < 0.0) std::reverse(vertices_.begin(), vertices_.end());
  outward_normals_.reserve(vertices_.size());
  for (std::size_t i = 0; i < vertices_.size(); ++i) {
    const Vec2 e = vertices_[(i + 1) % vertices_.size()] - vertices_[i];
    outward_normals_.emplace_back(Vec2(e.y(), -e.x()).normalized());
  }
}

double ConvexPolygon::signedDistance(const Vec2& p, Vec2* gradient) const {
  const std::size_t n = vertices_.size();
  // Largest signed distance to an edge's supporting line: > 0 iff p is outside.
  double s = -std::numeric_limits<double>::infinity();
  std::size_t s_edge = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double si = outward_normals_[i].dot(p - vertices_[i]);
    if (si > s) { s = si; s_edge = i; }
  }
  if (s <= 0.0) {
    if (gradient) *gradient = outward_normals_[s_edge];
    return s;
  }
  double best = std::numeric_limits<double>::infinity();
  Vec2 best_delta = Vec2::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    const Vec2& a = vertices_[i];
    const Vec2 e = vertices_[(i + 1) % n] - a;
    const double t = std::clamp(e.dot(p - a) / e.squaredNorm(), 0.0, 1.0);
    const Vec2 delta = p - (a + t * e);
    const double d = delta.norm();
    if (d < best) { best = d; best_delta = delta; }
  }
  if (gradient) *gradient = best_delta / best;
  return best;
}

double signedDistance(const Shape& shape, const Vec2& p, Vec2* gradient) {
  return std::visit([&](const auto& s) { return s.signedDistance(p, gradient); }, shape);
}

BoundingDisc boundingDisc(const Shape& shape) {
  if (const auto* circle = std::get_if<Circle>(&shape)) return {circle->center(), circle->radius()};
  const auto& v = std::get<ConvexPolygon>(shape).vertices();
  Vec2 lo = v.front(), hi = v.front();
  for (const auto& q : v) {
    lo = lo.cwiseMin(q);
    hi = hi.cwiseMax(q);
  }
  const Vec2 c = 0.5 * (lo + hi);
  double r = 0.0;
  for (const auto& q : v) r = std::max(r, (q - c).norm());
  return {c, r};
}

bool sameShape(const Shape& a, const Shape& b) {
  if (a.index() != b.index()) return false;
  if (const auto* ca = std::get_if<Circle>(&a)) {
    const auto& cb = std::get<Circle>(b);
    return ca->center() == cb.center() && ca->radius() == cb.radius();
  }
  return std::get<ConvexPolygon>(a).vertices() == std::get<ConvexPolygon>(b).vertices();
}

}  // namespace riskplan::geometry
