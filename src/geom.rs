//! Plane geometry in f64 world pixels (y up): polygons, circles, overlap tests and the
//! original engine's mass formulas. Used by level validation, placement checks and goal
//! tests; the physics engine gets its shapes from here too.

use serde::{Deserialize, Serialize};

/// A 2-D point or vector in world pixels.
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct Vec2 {
    pub x: f64,
    pub y: f64,
}

impl Vec2 {
    pub const ZERO: Vec2 = Vec2 { x: 0.0, y: 0.0 };

    pub const fn new(x: f64, y: f64) -> Self {
        Vec2 { x, y }
    }
    pub fn dot(self, o: Vec2) -> f64 {
        self.x * o.x + self.y * o.y
    }
    pub fn cross(self, o: Vec2) -> f64 {
        self.x * o.y - self.y * o.x
    }
    pub fn length(self) -> f64 {
        libm::sqrt(self.dot(self))
    }
    pub fn length_sq(self) -> f64 {
        self.dot(self)
    }
    pub fn is_finite(self) -> bool {
        self.x.is_finite() && self.y.is_finite()
    }
    /// Rotates counter-clockwise by `angle` radians.
    pub fn rotated(self, angle: f64) -> Vec2 {
        let (s, c) = (libm::sin(angle), libm::cos(angle));
        Vec2::new(self.x * c - self.y * s, self.x * s + self.y * c)
    }
}

impl std::ops::Add for Vec2 {
    type Output = Vec2;
    fn add(self, o: Vec2) -> Vec2 {
        Vec2::new(self.x + o.x, self.y + o.y)
    }
}
impl std::ops::Sub for Vec2 {
    type Output = Vec2;
    fn sub(self, o: Vec2) -> Vec2 {
        Vec2::new(self.x - o.x, self.y - o.y)
    }
}
impl std::ops::Mul<f64> for Vec2 {
    type Output = Vec2;
    fn mul(self, k: f64) -> Vec2 {
        Vec2::new(self.x * k, self.y * k)
    }
}
impl std::ops::Neg for Vec2 {
    type Output = Vec2;
    fn neg(self) -> Vec2 {
        Vec2::new(-self.x, -self.y)
    }
}

/// Signed area: positive for counter-clockwise vertex order.
pub fn signed_area(poly: &[Vec2]) -> f64 {
    let n = poly.len();
    let mut a = 0.0;
    for i in 0..n {
        a += poly[i].cross(poly[(i + 1) % n]);
    }
    a / 2.0
}

pub fn area(poly: &[Vec2]) -> f64 {
    signed_area(poly).abs()
}

/// Area centroid (independent of winding).
pub fn centroid(poly: &[Vec2]) -> Vec2 {
    let n = poly.len();
    let (mut cx, mut cy, mut a2) = (0.0, 0.0, 0.0);
    for i in 0..n {
        let (p, q) = (poly[i], poly[(i + 1) % n]);
        let c = p.cross(q);
        cx += (p.x + q.x) * c;
        cy += (p.y + q.y) * c;
        a2 += c;
    }
    Vec2::new(cx / (3.0 * a2), cy / (3.0 * a2))
}

/// Moment of inertia of a uniform polygon of mass `m` about the origin of its coordinates
/// (chipmunk's `cpMomentForPoly` with zero offset).
pub fn moment_for_poly(m: f64, poly: &[Vec2]) -> f64 {
    let n = poly.len();
    let (mut sum1, mut sum2) = (0.0, 0.0);
    for i in 0..n {
        let (v1, v2) = (poly[i], poly[(i + 1) % n]);
        let a = v2.cross(v1).abs();
        let b = v1.dot(v1) + v1.dot(v2) + v2.dot(v2);
        sum1 += a * b;
        sum2 += a;
    }
    (m * sum1) / (6.0 * sum2)
}

/// Moment of a thin rod of mass `m` from `a` to `b` about the origin (chipmunk's
/// `cpMomentForSegment`).
pub fn moment_for_segment(m: f64, a: Vec2, b: Vec2) -> f64 {
    let offset = (a + b) * 0.5;
    m * ((b - a).length_sq() / 12.0 + offset.length_sq())
}

/// Why a vertex list is not a usable convex polygon.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PolygonDefect {
    TooFewVertices,
    NonFinite,
    Degenerate,
    NonConvex,
}

impl std::fmt::Display for PolygonDefect {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            PolygonDefect::TooFewVertices => "a polygon needs at least 3 vertices",
            PolygonDefect::NonFinite => "a vertex coordinate is not a finite number",
            PolygonDefect::Degenerate => "the polygon has (almost) zero area or repeated vertices",
            PolygonDefect::NonConvex => "the polygon is not convex",
        })
    }
}

/// Checks that `poly` is a simple convex polygon of either winding.
pub fn check_convex(poly: &[Vec2]) -> Result<(), PolygonDefect> {
    if poly.len() < 3 {
        return Err(PolygonDefect::TooFewVertices);
    }
    if poly.iter().any(|p| !p.is_finite()) {
        return Err(PolygonDefect::NonFinite);
    }
    let a = signed_area(poly);
    if a.abs() < 1e-9 {
        return Err(PolygonDefect::Degenerate);
    }
    let n = poly.len();
    let sign = a.signum();
    for i in 0..n {
        let (p, q, r) = (poly[i], poly[(i + 1) % n], poly[(i + 2) % n]);
        if (q - p).length_sq() == 0.0 {
            return Err(PolygonDefect::Degenerate);
        }
        // Collinear vertices are allowed (cross == 0); a turn the wrong way is not.
        if (q - p).cross(r - q) * sign < -1e-9 {
            return Err(PolygonDefect::NonConvex);
        }
    }
    // A convex polygon's vertices wind around the centroid exactly once.
    let c = centroid(poly);
    let mut turn = 0.0;
    for i in 0..n {
        let (u, v) = (poly[i] - c, poly[(i + 1) % n] - c);
        turn += libm::atan2(u.cross(v), u.dot(v));
    }
    if (turn.abs() - 2.0 * std::f64::consts::PI).abs() > 1e-6 {
        return Err(PolygonDefect::NonConvex);
    }
    Ok(())
}

/// Returns the vertices in counter-clockwise order.
pub fn ccw(poly: &[Vec2]) -> Vec<Vec2> {
    let mut v = poly.to_vec();
    if signed_area(&v) < 0.0 {
        v.reverse();
    }
    v
}

/// Moves every edge of a convex polygon inward by `d` (a negative `d` grows it).
pub fn inset(poly: &[Vec2], d: f64) -> Vec<Vec2> {
    if d == 0.0 {
        return poly.to_vec();
    }
    let p = ccw(poly);
    let n = p.len();
    let normal = |i: usize| {
        let e = p[(i + 1) % n] - p[i];
        Vec2::new(e.y, -e.x) * (1.0 / e.length()) // outward for ccw
    };
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        // Intersect the two shifted edges meeting at vertex i.
        let (n0, n1) = (normal((i + n - 1) % n), normal(i));
        let denom = 1.0 + n0.dot(n1);
        let shift = if denom.abs() < 1e-12 { n1 * d } else { (n0 + n1) * (d / denom) };
        out.push(p[i] - shift);
    }
    out
}

/// A shape in world coordinates, for overlap tests.
#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    /// Convex polygon (any winding).
    Polygon(Vec<Vec2>),
    Circle {
        center: Vec2,
        radius: f64,
    },
}

impl Shape {
    pub fn area(&self) -> f64 {
        match self {
            Shape::Polygon(p) => area(p),
            Shape::Circle { radius, .. } => std::f64::consts::PI * radius * radius,
        }
    }

    pub fn translated(&self, d: Vec2) -> Shape {
        match self {
            Shape::Polygon(p) => Shape::Polygon(p.iter().map(|&v| v + d).collect()),
            Shape::Circle { center, radius } => Shape::Circle { center: *center + d, radius: *radius },
        }
    }

    /// The shape moved by the rigid motion that takes the origin to `pos` with rotation `angle`.
    pub fn transformed(&self, pos: Vec2, angle: f64) -> Shape {
        let (s, c) = (libm::sin(angle), libm::cos(angle));
        let t = |v: Vec2| Vec2::new(v.x * c - v.y * s + pos.x, v.x * s + v.y * c + pos.y);
        match self {
            Shape::Polygon(p) => Shape::Polygon(p.iter().map(|&v| t(v)).collect()),
            Shape::Circle { center, radius } => Shape::Circle { center: t(*center), radius: *radius },
        }
    }

    pub fn contains(&self, p: Vec2) -> bool {
        match self {
            Shape::Polygon(poly) => polygon_contains(poly, p),
            Shape::Circle { center, radius } => (p - *center).length_sq() <= radius * radius,
        }
    }

    pub fn aabb(&self) -> (Vec2, Vec2) {
        match self {
            Shape::Polygon(p) => points_aabb(p),
            Shape::Circle { center, radius } => {
                (Vec2::new(center.x - radius, center.y - radius), Vec2::new(center.x + radius, center.y + radius))
            }
        }
    }
}

/// The axis-aligned bounding box (lo, hi) of some points.
pub fn points_aabb<'a>(points: impl IntoIterator<Item = &'a Vec2>) -> (Vec2, Vec2) {
    let mut lo = Vec2::new(f64::INFINITY, f64::INFINITY);
    let mut hi = Vec2::new(f64::NEG_INFINITY, f64::NEG_INFINITY);
    for v in points {
        lo = Vec2::new(lo.x.min(v.x), lo.y.min(v.y));
        hi = Vec2::new(hi.x.max(v.x), hi.y.max(v.y));
    }
    (lo, hi)
}

/// Point in a convex polygon, boundary included.
pub fn polygon_contains(poly: &[Vec2], p: Vec2) -> bool {
    let n = poly.len();
    let sign = signed_area(poly).signum();
    (0..n).all(|i| (poly[(i + 1) % n] - poly[i]).cross(p - poly[i]) * sign >= 0.0)
}

/// Do two shapes overlap? Touching (zero distance) counts as overlap, as in the original
/// engine's placement check.
pub fn overlaps(a: &Shape, b: &Shape) -> bool {
    let ((alo, ahi), (blo, bhi)) = (a.aabb(), b.aabb());
    if alo.x > bhi.x || blo.x > ahi.x || alo.y > bhi.y || blo.y > ahi.y {
        return false;
    }
    match (a, b) {
        (Shape::Polygon(p), Shape::Polygon(q)) => !separated_by_edge(p, q) && !separated_by_edge(q, p),
        (Shape::Polygon(p), Shape::Circle { center, radius })
        | (Shape::Circle { center, radius }, Shape::Polygon(p)) => polygon_point_distance(p, *center) <= *radius,
        (Shape::Circle { center: c1, radius: r1 }, Shape::Circle { center: c2, radius: r2 }) => {
            (*c1 - *c2).length_sq() <= (r1 + r2) * (r1 + r2)
        }
    }
}

/// Distance between two shapes (0 when they overlap or touch).
pub fn distance(a: &Shape, b: &Shape) -> f64 {
    if overlaps(a, b) {
        return 0.0;
    }
    match (a, b) {
        (Shape::Polygon(p), Shape::Polygon(q)) => {
            let d1 = p.iter().map(|&v| polygon_point_distance(q, v)).fold(f64::INFINITY, f64::min);
            let d2 = q.iter().map(|&v| polygon_point_distance(p, v)).fold(f64::INFINITY, f64::min);
            d1.min(d2)
        }
        (Shape::Polygon(p), Shape::Circle { center, radius })
        | (Shape::Circle { center, radius }, Shape::Polygon(p)) => polygon_point_distance(p, *center) - radius,
        (Shape::Circle { center: c1, radius: r1 }, Shape::Circle { center: c2, radius: r2 }) => {
            (*c1 - *c2).length() - r1 - r2
        }
    }
}

/// Is there an edge of `p` whose outer side holds all of `q` strictly?
fn separated_by_edge(p: &[Vec2], q: &[Vec2]) -> bool {
    let n = p.len();
    let sign = signed_area(p).signum();
    (0..n).any(|i| {
        let (a, b) = (p[i], p[(i + 1) % n]);
        let e = b - a;
        q.iter().all(|&v| e.cross(v - a) * sign < 0.0)
    })
}

/// Distance from `c` to a convex polygon (0 inside).
pub fn polygon_point_distance(poly: &[Vec2], c: Vec2) -> f64 {
    if polygon_contains(poly, c) {
        return 0.0;
    }
    let n = poly.len();
    (0..n).map(|i| segment_distance(poly[i], poly[(i + 1) % n], c)).fold(f64::INFINITY, f64::min)
}

/// Is `p` inside the polygon `poly` (any simple polygon, boundary included)? Container
/// regions need not be convex, so this is the crossing-number test, not the convex one.
pub fn point_in_polygon(poly: &[Vec2], p: Vec2) -> bool {
    let n = poly.len();
    let mut inside = false;
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        if segment_distance(a, b, p) == 0.0 {
            return true;
        }
        if (a.y > p.y) != (b.y > p.y) {
            let x = a.x + (p.y - a.y) / (b.y - a.y) * (b.x - a.x);
            if p.x < x {
                inside = !inside;
            }
        }
    }
    inside
}

/// Distance from `p` to the segment a-b.
pub fn segment_distance(a: Vec2, b: Vec2, p: Vec2) -> f64 {
    let e = b - a;
    let l2 = e.length_sq();
    let t = if l2 > 0.0 { ((p - a).dot(e) / l2).clamp(0.0, 1.0) } else { 0.0 };
    (p - (a + e * t)).length()
}

/// The wall pieces of a container: the original engine turns each segment of the polyline
/// into a quadrilateral, with corners offset by `±r` along each axis (not perpendicular to
/// the wall), and mitres interior corners along the bisector's quadrant. Reproduced exactly
/// because it is the level geometry the human data were recorded on.
pub fn container_walls(points: &[Vec2], width: f64) -> Vec<Vec<Vec2>> {
    let r = width / 2.0;
    let n = points.len();
    let angle = |v: Vec2| libm::atan2(v.y, v.x);
    // End caps depend only on which quadrant the segment direction falls in.
    let cap = |p: Vec2, dir: Vec2| -> (Vec2, Vec2) {
        use std::f64::consts::PI;
        let a = angle(dir);
        if a <= -PI / 4.0 && a >= -3.0 * PI / 4.0 {
            (Vec2::new(p.x - r, p.y), Vec2::new(p.x + r, p.y)) // downwards
        } else if a >= PI / 4.0 && a <= 3.0 * PI / 4.0 {
            (Vec2::new(p.x + r, p.y), Vec2::new(p.x - r, p.y)) // upwards
        } else if a >= -PI / 4.0 && a <= PI / 4.0 {
            (Vec2::new(p.x, p.y - r), Vec2::new(p.x, p.y + r)) // rightwards
        } else {
            (Vec2::new(p.x, p.y + r), Vec2::new(p.x, p.y - r)) // leftwards
        }
    };
    let two_pi = 2.0 * std::f64::consts::PI;
    let (mut prev1, mut prev2) = cap(points[0], points[1] - points[0]);
    let mut out = Vec::with_capacity(n - 1);
    for i in 1..n - 1 {
        let pi = points[i];
        let angm = angle(points[i - 1] - pi);
        let angp = angle(points[i + 1] - pi);
        let angi = (angm - angp) % two_pi; // remainder keeps the dividend's sign, as in JS
        let mut angn = (angp + angi / 2.0) % two_pi;
        if angn < 0.0 {
            angn += two_pi;
        }
        let xdiff = if libm::cos(angn) >= 0.0 { r } else { -r };
        let ydiff = if libm::sin(angn) >= 0.0 { r } else { -r };
        let mut next3 = Vec2::new(pi.x + xdiff, pi.y + ydiff);
        let mut next4 = Vec2::new(pi.x - xdiff, pi.y - ydiff);
        if (next3 - prev2).cross(next4 - prev2) > 0.0 {
            std::mem::swap(&mut next3, &mut next4);
        }
        out.push(vec![prev1, prev2, next3, next4]);
        prev1 = next4;
        prev2 = next3;
    }
    let last = points[n - 1];
    let (a, b) = cap(last, points[n - 2] - last);
    // The final cap pairs the other way round: (next3, next4) = the cap's (first, second).
    out.push(vec![prev1, prev2, a, b]);
    out
}

/// Mass properties in the original engine's conventions: the centre of mass is the body
/// position, and the moment is about it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MassProps {
    pub mass: f64,
    pub moment: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(x: f64, y: f64) -> Vec2 {
        Vec2::new(x, y)
    }

    #[test]
    fn point_in_polygon_handles_non_convex_regions() {
        // A U-shaped polygon: the notch is outside.
        let u = [
            v(0.0, 0.0),
            v(30.0, 0.0),
            v(30.0, 30.0),
            v(20.0, 30.0),
            v(20.0, 10.0),
            v(10.0, 10.0),
            v(10.0, 30.0),
            v(0.0, 30.0),
        ];
        assert!(point_in_polygon(&u, v(5.0, 20.0)));
        assert!(!point_in_polygon(&u, v(15.0, 20.0)));
        assert!(point_in_polygon(&u, v(15.0, 5.0)));
        assert!(point_in_polygon(&u, v(10.0, 20.0)), "boundary counts as inside");
    }

    #[test]
    fn square_area_centroid_moment() {
        let sq = [v(0.0, 0.0), v(0.0, 2.0), v(2.0, 2.0), v(2.0, 0.0)];
        assert_eq!(area(&sq), 4.0);
        assert_eq!(centroid(&sq), v(1.0, 1.0));
        let centred: Vec<Vec2> = sq.iter().map(|&p| p - v(1.0, 1.0)).collect();
        // m (w^2 + h^2) / 12
        assert!((moment_for_poly(3.0, &centred) - 3.0 * 8.0 / 12.0).abs() < 1e-12);
    }

    #[test]
    fn convexity() {
        assert_eq!(check_convex(&[v(0.0, 0.0), v(1.0, 0.0)]), Err(PolygonDefect::TooFewVertices));
        assert_eq!(check_convex(&[v(0.0, 0.0), v(1.0, 1.0), v(2.0, 2.0)]), Err(PolygonDefect::Degenerate));
        let dart = [v(0.0, 0.0), v(2.0, 1.0), v(4.0, 0.0), v(2.0, 4.0)];
        assert_eq!(check_convex(&dart), Err(PolygonDefect::NonConvex));
        let bow = [v(0.0, 0.0), v(2.0, 2.0), v(2.0, 0.0), v(0.0, 2.0)];
        assert!(check_convex(&bow).is_err());
        assert!(check_convex(&[v(0.0, 0.0), v(0.0, 1.0), v(1.0, 0.0)]).is_ok());
    }

    #[test]
    fn overlap_counts_touching() {
        let a = Shape::Polygon(vec![v(0.0, 0.0), v(0.0, 1.0), v(1.0, 1.0), v(1.0, 0.0)]);
        let b = a.translated(v(1.0, 0.0));
        let c = a.translated(v(1.0001, 0.0));
        assert!(overlaps(&a, &b));
        assert!(!overlaps(&a, &c));
        let ball = Shape::Circle { center: v(2.0, 0.5), radius: 1.0 };
        assert!(overlaps(&a, &ball));
        let ball2 = Shape::Circle { center: v(2.0, 2.0), radius: 1.0 };
        assert!(!overlaps(&a, &ball2)); // corner at distance sqrt(2) > 1
    }

    #[test]
    fn inset_shrinks_square() {
        let sq = [v(0.0, 0.0), v(0.0, 2.0), v(2.0, 2.0), v(2.0, 0.0)];
        let s = inset(&sq, 0.5);
        assert!((area(&s) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn u_container_walls() {
        // Basic's goal: a U of width 10 from (330,100) down to (330,5), across, up to (375,100).
        let pts = [v(330.0, 100.0), v(330.0, 5.0), v(375.0, 5.0), v(375.0, 100.0)];
        let w = container_walls(&pts, 10.0);
        assert_eq!(w.len(), 3);
        assert_eq!(w[0], vec![v(325.0, 100.0), v(335.0, 100.0), v(335.0, 10.0), v(325.0, 0.0)]);
        assert_eq!(w[1], vec![v(325.0, 0.0), v(335.0, 10.0), v(370.0, 10.0), v(380.0, 0.0)]);
        assert_eq!(w[2], vec![v(380.0, 0.0), v(370.0, 10.0), v(370.0, 100.0), v(380.0, 100.0)]);
        for piece in &w {
            assert!(check_convex(piece).is_ok());
        }
    }
}
