//! Clipping to the image rectangle in pixel coordinates, so that shapes far outside the view
//! never reach the rasteriser (whose fill of huge off-image polygons leaves artefacts) and
//! nothing is drawn outside the plot area.

/// An axis-aligned rectangle, pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rect {
    /// Left edge.
    pub x0: f64,
    /// Top edge.
    pub y0: f64,
    /// Right edge.
    pub x1: f64,
    /// Bottom edge.
    pub y1: f64,
}

type P = (f64, f64);
/// One window edge: which side is inside, and where a segment crosses it.
type Edge = (fn(P, &Rect) -> bool, fn(P, P, &Rect) -> P);

/// Sutherland-Hodgman: the part of polygon `pts` inside `r` (any simple polygon against the
/// convex window; empty when nothing is inside).
pub fn clip_polygon(pts: &[P], r: &Rect) -> Vec<P> {
    let edges: [Edge; 4] = [
        (|p, r| p.0 >= r.x0, |a, b, r| at_x(a, b, r.x0)),
        (|p, r| p.0 <= r.x1, |a, b, r| at_x(a, b, r.x1)),
        (|p, r| p.1 >= r.y0, |a, b, r| at_y(a, b, r.y0)),
        (|p, r| p.1 <= r.y1, |a, b, r| at_y(a, b, r.y1)),
    ];
    let mut out: Vec<P> = pts.to_vec();
    for (inside, cut) in edges {
        let input = std::mem::take(&mut out);
        let Some(&last) = input.last() else { return out };
        let mut prev = last;
        for &cur in &input {
            match (inside(cur, r), inside(prev, r)) {
                (true, true) => out.push(cur),
                (true, false) => {
                    out.push(cut(prev, cur, r));
                    out.push(cur);
                }
                (false, true) => out.push(cut(prev, cur, r)),
                (false, false) => {}
            }
            prev = cur;
        }
    }
    out
}

fn at_x(a: P, b: P, x: f64) -> P {
    let t = (x - a.0) / (b.0 - a.0);
    (x, a.1 + t * (b.1 - a.1))
}

fn at_y(a: P, b: P, y: f64) -> P {
    let t = (y - a.1) / (b.1 - a.1);
    (a.0 + t * (b.0 - a.0), y)
}

/// Liang-Barsky per segment: the visible runs of polyline `pts` inside `r`.
pub fn clip_polyline(pts: &[P], r: &Rect) -> Vec<Vec<P>> {
    let mut runs: Vec<Vec<P>> = Vec::new();
    let mut cur: Vec<P> = Vec::new();
    for w in pts.windows(2) {
        match clip_segment(w[0], w[1], r) {
            Some((a, b, cut_end)) => {
                if cur.last().is_none_or(|l| l.0 != a.0 || l.1 != a.1) {
                    if cur.len() > 1 {
                        runs.push(std::mem::take(&mut cur));
                    }
                    cur.clear();
                    cur.push(a);
                }
                cur.push(b);
                if cut_end {
                    runs.push(std::mem::take(&mut cur));
                }
            }
            None => {
                if cur.len() > 1 {
                    runs.push(std::mem::take(&mut cur));
                }
                cur.clear();
            }
        }
    }
    if cur.len() > 1 {
        runs.push(cur);
    }
    runs
}

/// The part of segment a-b inside `r`, and whether b itself was cut off.
fn clip_segment(a: P, b: P, r: &Rect) -> Option<(P, P, bool)> {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let (mut t0, mut t1) = (0.0_f64, 1.0_f64);
    for (p, q) in [(-dx, a.0 - r.x0), (dx, r.x1 - a.0), (-dy, a.1 - r.y0), (dy, r.y1 - a.1)] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let t = q / p;
            if p < 0.0 {
                t0 = t0.max(t);
            } else {
                t1 = t1.min(t);
            }
        }
    }
    if t0 > t1 {
        return None;
    }
    let at = |t: f64| (a.0 + t * dx, a.1 + t * dy);
    Some((at(t0), at(t1), t1 < 1.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    const R: Rect = Rect { x0: 0.0, y0: 0.0, x1: 100.0, y1: 100.0 };

    fn inside(p: &P) -> bool {
        (R.x0 - 1e-9..=R.x1 + 1e-9).contains(&p.0) && (R.y0 - 1e-9..=R.y1 + 1e-9).contains(&p.1)
    }

    #[test]
    fn polygons_are_cut_to_the_window() {
        // A huge square around the window becomes the window itself.
        let big = [(-1e5, -1e5), (1e5, -1e5), (1e5, 1e5), (-1e5, 1e5)];
        let c = clip_polygon(&big, &R);
        assert!(c.iter().all(inside) && c.len() == 4, "{c:?}");
        // Wholly outside: nothing.
        assert!(clip_polygon(&[(200.0, 0.0), (300.0, 0.0), (300.0, 50.0)], &R).is_empty());
        // Straddling: every vertex inside, the inside vertex kept.
        let c = clip_polygon(&[(50.0, 50.0), (150.0, 50.0), (150.0, 150.0)], &R);
        assert!(c.iter().all(inside) && c.contains(&(50.0, 50.0)));
    }

    #[test]
    fn polylines_keep_only_their_visible_runs() {
        // In, out, in again: two runs, every point inside.
        let line = [(10.0, 10.0), (90.0, 10.0), (200.0, 10.0), (200.0, 90.0), (90.0, 90.0)];
        let runs = clip_polyline(&line, &R);
        assert_eq!(runs.len(), 2, "{runs:?}");
        assert!(runs.iter().flatten().all(inside));
        assert_eq!(runs[0][0], (10.0, 10.0));
        assert_eq!(runs[1].last(), Some(&(90.0, 90.0)));
        // Crossing the window without a vertex in it: one cut run.
        let runs = clip_polyline(&[(-50.0, 50.0), (150.0, 50.0)], &R);
        assert_eq!(runs, vec![vec![(0.0, 50.0), (100.0, 50.0)]]);
        assert!(clip_polyline(&[(-5.0, -5.0), (-5.0, 500.0)], &R).is_empty());
    }
}
