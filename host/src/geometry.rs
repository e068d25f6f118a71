//! The road-aligned frame and Cartesian coordinates, and the footprints' collision check.
//!
//! The reference line starts at the origin heading along +x and is a straight line or an
//! arc of constant curvature `k`, or a straight line that turns into the arc along a
//! clothoid (curvature linear in `s`, as roads are built) over `entry = (start, length)`;
//! `d` is measured to the left of it. A point (s, d) lies at `c(s) + d n(s)`, with `c` the
//! line and `n` its left normal.

/// Road geometry: the reference line.
#[derive(Clone, Copy, Debug)]
pub struct ReferenceLine {
    /// Curvature of the arc, 1/m.
    pub k: f64,
    /// Where the curvature builds up from zero to `k`: `(start, length)` along the line, m.
    /// `None`: the arc from `s = 0`.
    pub entry: Option<(f64, f64)>,
}

/// Simpson intervals over a clothoid for its Cartesian position (the error falls with the
/// fourth power of the interval: below a micrometre for 100 m turning 0.25 rad).
const CLOTHOID_INTERVALS: usize = 64;

impl ReferenceLine {
    /// An arc (a straight line for `k = 0`) from the origin.
    pub fn arc(k: f64) -> Self {
        ReferenceLine { k, entry: None }
    }

    /// Curvature at `s`, 1/m.
    pub fn curvature(&self, s: f64) -> f64 {
        match self.entry {
            None => self.k,
            Some((a, l)) => self.k * ((s - a) / l).clamp(0.0, 1.0),
        }
    }

    /// Heading of the reference line at `s`, rad.
    pub fn heading(&self, s: f64) -> f64 {
        match self.entry {
            None => self.k * s,
            Some((a, l)) => {
                let u = (s - a).max(0.0);
                if u <= l {
                    self.k * u * u / (2.0 * l)
                } else {
                    self.k * (u - 0.5 * l)
                }
            }
        }
    }

    /// Cartesian position of the reference line at `s`.
    fn centre(&self, s: f64) -> (f64, f64) {
        let k = self.k;
        let Some((a, l)) = self.entry else {
            if k.abs() < 1e-12 {
                return (s, 0.0);
            }
            let (sin, cos) = (k * s).sin_cos();
            return (sin / k, (1.0 - cos) / k);
        };
        if s <= a {
            return (s, 0.0);
        }
        // Along the clothoid by Simpson's rule, then along the arc in closed form.
        let u = (s - a).min(l);
        let n = CLOTHOID_INTERVALS;
        let h = u / n as f64;
        let (mut x, mut y) = (0.0, 0.0);
        for i in 0..=n {
            let w = match i {
                0 => 1.0,
                _ if i == n => 1.0,
                _ if i % 2 == 1 => 4.0,
                _ => 2.0,
            };
            let (sin, cos) = self.heading(a + i as f64 * h).sin_cos();
            x += w * cos;
            y += w * sin;
        }
        let (x1, y1) = (a + x * h / 3.0, y * h / 3.0);
        let rest = s - a - u;
        if rest <= 0.0 {
            return (x1, y1);
        }
        let th1 = self.heading(a + l);
        let (s1, c1) = th1.sin_cos();
        if k.abs() < 1e-12 {
            return (x1 + rest * c1, y1 + rest * s1);
        }
        let (s2, c2) = (th1 + k * rest).sin_cos();
        (x1 + (s2 - s1) / k, y1 + (c1 - c2) / k)
    }

    /// Cartesian position of (s, d).
    pub fn to_xy(&self, s: f64, d: f64) -> (f64, f64) {
        let (cx, cy) = self.centre(s);
        let (sin, cos) = self.heading(s).sin_cos();
        (cx - d * sin, cy + d * cos)
    }

    /// Road-frame (s, d) of a Cartesian point (the projection onto the line).
    pub fn to_sd(&self, x: f64, y: f64) -> (f64, f64) {
        let Some((a, l)) = self.entry else {
            return arc_sd(self.k, x, y);
        };
        if x <= a {
            return (x, y);
        }
        // Beyond the clothoid the projection onto the arc is exact; within it, Newton on
        // (p - c(s)) . t(s) = 0 from the nearer end, whose derivative -1 + curvature d stays
        // near -1 on a road.
        let end = a + l;
        let (xe, ye) = self.centre(end);
        let th = self.heading(end);
        let (sin, cos) = th.sin_cos();
        let (dx, dy) = (x - xe, y - ye);
        // The point relative to the clothoid's end, in the frame of the arc that follows.
        let (along, across) = (dx * cos + dy * sin, -dx * sin + dy * cos);
        if along >= 0.0 {
            let (u, d) = arc_sd(self.k, along, across);
            if u >= 0.0 {
                return (end + u, d);
            }
        }
        let mut s = x.min(end);
        for _ in 0..20 {
            let (cx, cy) = self.centre(s);
            let (sin, cos) = self.heading(s).sin_cos();
            let (px, py) = (x - cx, y - cy);
            let g = px * cos + py * sin;
            let d = -px * sin + py * cos;
            let step = g / (1.0 - self.curvature(s) * d);
            s += step;
            if step.abs() < 1e-10 {
                break;
            }
        }
        let (cx, cy) = self.centre(s);
        let (sin, cos) = self.heading(s).sin_cos();
        (s, -(x - cx) * sin + (y - cy) * cos)
    }
}

/// Road-frame (s, d) of a Cartesian point on an arc of curvature `k` from the origin heading
/// along +x (a straight line for `k = 0`).
fn arc_sd(k: f64, x: f64, y: f64) -> (f64, f64) {
    if k.abs() < 1e-12 {
        return (x, y);
    }
    let r = 1.0 / k;
    // Centre of curvature at (0, r); angle swept from the start.
    let (dx, dy) = (x, r - y);
    let th = if r > 0.0 {
        dx.atan2(dy)
    } else {
        (-dx).atan2(-dy)
    };
    let rho = (dx * dx + dy * dy).sqrt();
    (th / k, r - rho * r.signum())
}

/// A rectangle: centre, heading, length, width.
#[derive(Clone, Copy, Debug)]
pub struct Footprint {
    /// Centre.
    pub x: f64,
    /// Centre.
    pub y: f64,
    /// Heading, rad.
    pub heading: f64,
    /// Length, m.
    pub length: f64,
    /// Width, m.
    pub width: f64,
}

impl Footprint {
    fn corners(&self) -> [(f64, f64); 4] {
        let (s, c) = self.heading.sin_cos();
        let (hl, hw) = (0.5 * self.length, 0.5 * self.width);
        let mut out = [(0.0, 0.0); 4];
        for (i, (a, b)) in [(hl, hw), (-hl, hw), (-hl, -hw), (hl, -hw)]
            .iter()
            .enumerate()
        {
            out[i] = (self.x + a * c - b * s, self.y + a * s + b * c);
        }
        out
    }
}

fn seg_dist(p: (f64, f64), a: (f64, f64), b: (f64, f64)) -> f64 {
    let (abx, aby) = (b.0 - a.0, b.1 - a.1);
    let t = (((p.0 - a.0) * abx + (p.1 - a.1) * aby) / (abx * abx + aby * aby)).clamp(0.0, 1.0);
    let (qx, qy) = (a.0 + t * abx - p.0, a.1 + t * aby - p.1);
    (qx * qx + qy * qy).sqrt()
}

/// Signed clearance between two rectangles: the distance between them when apart, minus the
/// smallest separating-axis penetration when they overlap (so `<= 0` is a collision).
pub fn clearance(a: &Footprint, b: &Footprint) -> f64 {
    let ca = a.corners();
    let cb = b.corners();
    // Separating axis theorem on the four edge normals.
    let mut min_pen = f64::INFINITY;
    let mut separated = false;
    for h in [
        a.heading,
        a.heading + std::f64::consts::FRAC_PI_2,
        b.heading,
        b.heading + std::f64::consts::FRAC_PI_2,
    ] {
        let (s, c) = h.sin_cos();
        let proj = |p: &(f64, f64)| p.0 * c + p.1 * s;
        let (mut a0, mut a1, mut b0, mut b1) = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        for p in &ca {
            a0 = a0.min(proj(p));
            a1 = a1.max(proj(p));
        }
        for p in &cb {
            b0 = b0.min(proj(p));
            b1 = b1.max(proj(p));
        }
        let pen = a1.min(b1) - a0.max(b0);
        if pen <= 0.0 {
            separated = true;
        }
        min_pen = min_pen.min(pen);
    }
    if !separated {
        return -min_pen;
    }
    let mut d = f64::INFINITY;
    for i in 0..4 {
        for p in &cb {
            d = d.min(seg_dist(*p, ca[i], ca[(i + 1) % 4]));
        }
        for p in &ca {
            d = d.min(seg_dist(*p, cb[i], cb[(i + 1) % 4]));
        }
    }
    d
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rect(x: f64, y: f64, h: f64) -> Footprint {
        Footprint {
            x,
            y,
            heading: h,
            length: 4.0,
            width: 2.0,
        }
    }

    #[test]
    fn clearance_of_aligned_and_rotated_rectangles() {
        // 6 m apart centre to centre along x: 2 m gap.
        assert!((clearance(&rect(0.0, 0.0, 0.0), &rect(6.0, 0.0, 0.0)) - 2.0).abs() < 1e-12);
        // Side by side, 3 m apart: 1 m gap.
        assert!((clearance(&rect(0.0, 0.0, 0.0), &rect(0.0, 3.0, 0.0)) - 1.0).abs() < 1e-12);
        // Overlapping by 0.5 m laterally.
        assert!((clearance(&rect(0.0, 0.0, 0.0), &rect(1.0, 1.5, 0.0)) + 0.5).abs() < 1e-12);
        // Diagonal gap: corners (2,1) and (3,2) -> sqrt(2).
        assert!(
            (clearance(&rect(0.0, 0.0, 0.0), &rect(5.0, 3.0, 0.0)) - 2f64.sqrt()).abs() < 1e-12
        );
        // A rectangle rotated 90 degrees, its corner region: touching counts as <= 0.
        let c = clearance(
            &rect(0.0, 0.0, 0.0),
            &rect(3.0, 0.0, std::f64::consts::FRAC_PI_2),
        );
        assert!(c.abs() < 1e-12, "{c}");
    }

    #[test]
    fn frame_round_trips_on_arcs() {
        for k in [0.0, 1.0 / 300.0, -1.0 / 300.0] {
            let f = ReferenceLine::arc(k);
            for (s, d) in [(0.0, 0.0), (100.0, 1.5), (400.0, -2.0), (900.0, 4.5)] {
                let (x, y) = f.to_xy(s, d);
                let (s2, d2) = f.to_sd(x, y);
                assert!(
                    (s - s2).abs() < 1e-9 && (d - d2).abs() < 1e-9,
                    "k {k}: ({s},{d}) -> ({s2},{d2})"
                );
            }
        }
    }

    #[test]
    fn frame_round_trips_through_a_clothoid_into_an_arc() {
        for k in [1.0 / 200.0, -1.0 / 200.0] {
            let f = ReferenceLine {
                k,
                entry: Some((150.0, 80.0)),
            };
            for (s, d) in [
                (10.0, 1.5),
                (150.0, -1.0),
                (170.0, 4.5),
                (229.0, 2.0),
                (231.0, -2.0),
                (600.0, 8.0),
            ] {
                let (x, y) = f.to_xy(s, d);
                let (s2, d2) = f.to_sd(x, y);
                assert!(
                    (s - s2).abs() < 1e-6 && (d - d2).abs() < 1e-6,
                    "k {k}: ({s},{d}) -> ({s2},{d2})"
                );
            }
            // The heading is continuous and the arc's curvature holds beyond the clothoid:
            // a step of 1 m turns by k m.
            let (h0, h1) = (f.heading(400.0), f.heading(401.0));
            assert!((h1 - h0 - k).abs() < 1e-12);
            // The line is continuous where the clothoid ends: 1 mm on either side.
            let (xa, ya) = f.to_xy(229.9995, 0.0);
            let (xb, yb) = f.to_xy(230.0005, 0.0);
            assert!(((xb - xa).hypot(yb - ya) - 1e-3).abs() < 1e-6);
        }
    }
}
