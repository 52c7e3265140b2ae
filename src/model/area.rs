//! The floor area of interest (`[area]` in the config): detections whose
//! floor point falls outside it are ignored.

use serde::Deserialize;

/// `[area]`: a rectangle (`x`, `y`) or a polygon (`polygon`) on the floor.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Area {
    /// `[x_min, x_max]` in metres.
    pub x: Option<[f64; 2]>,
    /// `[y_min, y_max]` in metres.
    pub y: Option<[f64; 2]>,
    /// Polygon vertices `[[x, y], ...]` in order.
    pub polygon: Option<Vec<[f64; 2]>>,
}

impl Area {
    /// Whether a floor point lies inside the area.
    pub fn contains(&self, x: f64, y: f64) -> bool {
        if let Some(poly) = &self.polygon {
            return point_in_polygon(poly, x, y);
        }
        let inside = |r: &Option<[f64; 2]>, v: f64| r.is_none_or(|[lo, hi]| v >= lo && v <= hi);
        inside(&self.x, x) && inside(&self.y, y)
    }
}

/// Even-odd rule.
fn point_in_polygon(poly: &[[f64; 2]], x: f64, y: f64) -> bool {
    let mut inside = false;
    let mut j = poly.len().wrapping_sub(1);
    for i in 0..poly.len() {
        let ([xi, yi], [xj, yj]) = (poly[i], poly[j]);
        if (yi > y) != (yj > y) && x < (xj - xi) * (y - yi) / (yj - yi) + xi {
            inside = !inside;
        }
        j = i;
    }
    inside
}

/// The area the even-odd rule sees inside a polygon, approximated by the
/// absolute shoelace sum (exact for a simple polygon; zero for a degenerate
/// one, whose vertices are repeated or on one line).
fn polygon_area(poly: &[[f64; 2]]) -> f64 {
    let n = poly.len();
    let twice: f64 = (0..n)
        .map(|i| {
            let ([x0, y0], [x1, y1]) = (poly[i], poly[(i + 1) % n]);
            x0 * y1 - x1 * y0
        })
        .sum();
    0.5 * twice.abs()
}

impl Area {
    /// Checks the bounds and the polygon; on failure, the reason.
    pub fn validate(&self) -> std::result::Result<(), String> {
        let ordered =
            |r: &Option<[f64; 2]>| r.is_none_or(|[a, b]| a.is_finite() && b.is_finite() && a < b);
        if !ordered(&self.x) || !ordered(&self.y) {
            return Err("x and y must be [min, max] with min < max".into());
        }
        match &self.polygon {
            Some(_) if self.x.is_some() || self.y.is_some() => {
                Err("give either x/y or polygon, not both".into())
            }
            Some(p) if p.len() < 3 => Err("polygon needs at least 3 vertices".into()),
            Some(p) if p.iter().flatten().any(|v| !v.is_finite()) => {
                Err("polygon has a non-finite vertex".into())
            }
            Some(p) if polygon_area(p).is_nan() || polygon_area(p) <= 1e-6 => Err(format!(
                "polygon encloses no floor (area {:.3e} m^2): its vertices are repeated or on one line, so every detection would be dropped",
                polygon_area(p)
            )),
            _ => Ok(()),
        }
    }
}
