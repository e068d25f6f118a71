//! The road-aligned frame and Cartesian coordinates, and the footprints' collision check.
//!
//! The reference line is a straight line or an arc of constant curvature `k` starting at the
//! origin heading along +x; `d` is measured to the left of it. A point (s, d) lies at
//! `c(s) + d n(s)`, with `c(s) = (sin(ks)/k, (1 - cos(ks))/k)` and `n` the left normal.

/// Road geometry: the reference line's curvature.
#[derive(Clone, Copy, Debug)]
pub struct Frame {
    /// Curvature, 1/m.
    pub k: f64,
}

impl Frame {
    /// Heading of the reference line at `s`, rad.
    pub fn heading(&self, s: f64) -> f64 {
        self.k * s
    }

    /// Cartesian position of (s, d).
    pub fn to_xy(&self, s: f64, d: f64) -> (f64, f64) {
        let th = self.k * s;
        let (sin, cos) = th.sin_cos();
        let (cx, cy) = if self.k.abs() < 1e-12 {
            (s, 0.0)
        } else {
            (sin / self.k, (1.0 - cos) / self.k)
        };
        (cx - d * sin, cy + d * cos)
    }

    /// Road-frame (s, d) of a Cartesian point (the projection onto the arc).
    pub fn to_sd(&self, x: f64, y: f64) -> (f64, f64) {
        if self.k.abs() < 1e-12 {
            return (x, y);
        }
        let r = 1.0 / self.k;
        // Centre of curvature at (0, r); angle swept from the start.
        let (dx, dy) = (x, r - y);
        let th = if r > 0.0 {
            dx.atan2(dy)
        } else {
            (-dx).atan2(-dy)
        };
        let rho = (dx * dx + dy * dy).sqrt();
        (th / self.k, r - rho * r.signum())
    }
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
            let f = Frame { k };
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
}
