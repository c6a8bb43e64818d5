//! Sub-pixel edge points on the predicted image of a runway boundary.
//!
//! A boundary of the runway model is projected with the current pose; at stations along it a
//! profile is sampled across it from the inside outward, and the edge is the *outermost*
//! significant extremum of the profile's derivative, located to a fraction of a pixel by a
//! parabola. Outermost, because the true boundary of a marked runway is the outer side of its
//! edge stripe (land, then paint, then asphalt) and of the threshold (grass, then asphalt and
//! bars): the strongest step is often the inner one.

use crate::horizon::profile::bilinear;
use alight_geometry::runway::{Boundary, RunwayModel, RunwayPose};
use alight_geometry::Camera;
use alight_image::GrayImage;
use nalgebra::{Point2, Vector2, Vector3};

/// Tuning of the edge measurement.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeasureParams {
    /// Half-length of the search across the predicted boundary, pixels.
    pub search_px: f64,
    /// Spacing of stations along the boundary in the image, pixels.
    pub station_px: f64,
    /// A derivative extremum counts when it is at least this fraction of the profile's largest.
    pub relative: f32,
    /// Smallest derivative accepted, gray levels per pixel.
    pub min_step: f32,
}

impl Default for MeasureParams {
    fn default() -> Self {
        MeasureParams {
            search_px: 3.0,
            station_px: 1.5,
            relative: 0.4,
            min_step: 4.0,
        }
    }
}

/// One station: where the boundary is predicted and which way is outward (image, unit).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Station {
    /// Predicted position, image pixels (distorted, as the frame is).
    pub at: Point2<f64>,
    /// Outward unit normal, image.
    pub outward: Vector2<f64>,
}

/// The runway-frame parameter range `[s0, s1]` of a boundary used for measurement, metres along
/// its direction, leaving a margin at the corners where two boundaries' profiles mix.
fn span(model: &RunwayModel, b: Boundary) -> (f64, f64) {
    let w2 = model.width_m / 2.0;
    match b {
        Boundary::Left | Boundary::Right | Boundary::Centreline => (0.0, model.length_m),
        Boundary::Threshold | Boundary::FarEnd => (-0.85 * w2, 0.85 * w2),
    }
}

/// The runway-frame direction that points outward of boundary `b`.
fn outward_dir(b: Boundary) -> Vector3<f64> {
    match b {
        Boundary::Left => -Vector3::y(),
        Boundary::Right => Vector3::y(),
        Boundary::Threshold => -Vector3::x(),
        Boundary::FarEnd => Vector3::x(),
        Boundary::Centreline => Vector3::y(),
    }
}

/// Where stations go along a boundary, pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Spacing {
    /// Distance between stations in the image.
    pub step_px: f64,
    /// Least distance from the frame's border.
    pub margin_px: f64,
    /// No stations this close to the vanishing point, where the side edges merge.
    pub vp_gap_px: f64,
}

/// Stations along the image of boundary `b` under `pose`, spaced as `sp` says, skipping the
/// corners.
pub fn stations(
    camera: &Camera,
    model: &RunwayModel,
    pose: &RunwayPose,
    b: Boundary,
    sp: &Spacing,
) -> Vec<Station> {
    let (step_px, margin_px, vp_gap_px) = (sp.step_px, sp.margin_px, sp.vp_gap_px);
    let (p0, dir) = model.boundary(b);
    let (s0, s1) = span(model, b);
    let out3 = outward_dir(b);
    let project = |s: f64| camera.project(&pose.to_cam(&(p0 + dir * s)));
    let vp = camera.project(&(pose.rotation * Vector3::x()));
    let inside = |p: &Point2<f64>| {
        p.x >= margin_px
            && p.y >= margin_px
            && p.x <= camera.width as f64 - 1.0 - margin_px
            && p.y <= camera.height as f64 - 1.0 - margin_px
    };
    let mut out = Vec::new();
    // side edges start a little past the threshold so the threshold's own profile stays out
    let corner_gap = 0.02 * model.width_m.max(1.0);
    let mut s = if matches!(b, Boundary::Left | Boundary::Right) {
        s0 + corner_gap
    } else {
        s0
    };
    let ds0 = (s1 - s0) / 4000.0;
    let mut guard = 0;
    while s <= s1 && guard < 4000 {
        guard += 1;
        let (Some(p), Some(q)) = (project(s), project(s + ds0)) else {
            break;
        };
        let rate = (q - p).norm() / ds0; // pixels per metre here
        if rate < 1e-9 {
            break;
        }
        let near_vp = vp.is_some_and(|v| (p - v).norm() < vp_gap_px);
        if inside(&p) && !near_vp {
            // outward: the image direction of a small step outward on the ground
            let pt = p0 + dir * s;
            if let Some(o) = camera.project(&pose.to_cam(&(pt + out3 * 0.01))) {
                let tangent = (q - p).normalize();
                let mut n = Vector2::new(-tangent.y, tangent.x);
                if n.dot(&(o - p)) < 0.0 {
                    n = -n;
                }
                out.push(Station { at: p, outward: n });
            }
        }
        s += step_px / rate;
    }
    out
}

/// Measures the edge at `st`: the outermost significant derivative extremum within
/// `search_px`, as an image point; `None` when the profile has no step (or leaves the frame).
/// `scratch` holds the profile.
pub fn measure(
    frame: &GrayImage,
    st: &Station,
    p: &MeasureParams,
    scratch: &mut Vec<f32>,
) -> Option<Point2<f64>> {
    // half-pixel samples from inside (-) to outside (+)
    let k = (p.search_px * 2.0).ceil() as i32 + 1;
    scratch.clear();
    for i in -k..=k {
        let q = st.at + st.outward * (i as f64 * 0.5);
        scratch.push(bilinear(frame, q.x, q.y)?);
    }
    // central differences, gray levels per pixel
    let n = scratch.len();
    let d: Vec<f32> = (1..n - 1)
        .map(|i| scratch[i + 1] - scratch[i - 1])
        .collect();
    let max = d.iter().fold(0.0f32, |m, x| m.max(x.abs()));
    if max < p.min_step {
        return None;
    }
    let floor = (p.relative * max).max(p.min_step);
    // from the outside in: the first local extremum of |d| above the floor
    for j in (1..d.len() - 1).rev() {
        let a = d[j].abs();
        if a >= floor && a >= d[j - 1].abs() && a >= d[j + 1].abs() && d[j].signum() != 0.0 {
            let (l, c, r) = (d[j - 1] * d[j].signum(), a, d[j + 1] * d[j].signum());
            let den = l - 2.0 * c + r;
            let frac = if den.abs() > 1e-6 {
                (0.5 * (l - r) / den).clamp(-0.5, 0.5)
            } else {
                0.0
            };
            // d[j] sits at sample j + 1, i.e. offset (j + 1 - k) half-pixels
            let off = ((j as f64 + 1.0 + frac as f64) - k as f64) * 0.5;
            return Some(st.at + st.outward * off);
        }
    }
    None
}

/// The marking pattern across a boundary: where, inward of it, the intensity may change, metres,
/// and which stretches share a level (the asphalt before and after the threshold bars is the same
/// asphalt, which is what makes the unresolved dark band before the bars measurable at range).
/// The first transition is the boundary itself (0 m).
#[derive(Clone, Debug, PartialEq)]
pub struct Pattern {
    /// Inward distances of the transitions, metres, ascending, starting at 0.
    pub inward_m: Vec<f64>,
    /// Level label of each stretch from the outside in: `inward_m.len() + 1` labels, 0 the
    /// outside, at most 4 distinct.
    pub levels: Vec<usize>,
    /// How far inward the pattern is known (no other paint), metres.
    pub clear_m: f64,
    /// The paint just inside marks the boundary as well as its first step does: a threshold's
    /// bars where paved ground goes on before it (a blast pad, a displaced threshold), so the
    /// step from the first stretch inside to the next counts as the boundary's contrast too.
    pub marked_by_paint: bool,
}

/// Standard normal CDF (Abramowitz and Stegun 7.1.26 for erf, error below 1.5e-7); 0 or 1
/// beyond 8 standard deviations, where the tail (below 7e-16) is under a double's resolution
/// of 1.
fn phi(x: f64) -> f64 {
    if x.abs() > 8.0 {
        return if x > 0.0 { 1.0 } else { 0.0 };
    }
    let z = x.abs() / std::f64::consts::SQRT_2;
    let t = 1.0 / (1.0 + 0.3275911 * z);
    let poly = t
        * (0.254829592
            + t * (-0.284496736 + t * (1.421413741 + t * (-1.453152027 + t * 1.061405429))));
    let erf = 1.0 - poly * (-z * z).exp();
    if x >= 0.0 {
        0.5 * (1.0 + erf)
    } else {
        0.5 * (1.0 - erf)
    }
}

/// A station of a template measurement: the predicted boundary point with the image offsets of
/// the pattern's transitions (pixels inward, from projecting them with the current pose).
#[derive(Clone, Debug, PartialEq)]
pub struct TemplateStation {
    /// Where and which way.
    pub station: Station,
    /// Inward offsets of the transitions, pixels (first 0).
    pub inward_px: Vec<f64>,
    /// Level labels of the stretches, as [`Pattern::levels`].
    pub levels: Vec<usize>,
    /// How far inward the profile may reach before it meets other features, pixels.
    pub reach_px: f64,
    /// As [`Pattern::marked_by_paint`].
    pub marked_by_paint: bool,
}

/// Template stations: [`stations`] plus the projected pattern at each.
pub fn template_stations(
    camera: &Camera,
    model: &RunwayModel,
    pose: &RunwayPose,
    b: Boundary,
    pattern: &Pattern,
    sp: &Spacing,
) -> Vec<TemplateStation> {
    let (p0, dir) = model.boundary(b);
    let out3 = outward_dir(b);
    stations(camera, model, pose, b, sp)
        .into_iter()
        .filter_map(|st| {
            // the ground point under the station: nearest along the boundary by projection
            let s = locate_on_boundary(camera, pose, &p0, &dir, &st.at)?;
            let g = p0 + dir * s;
            let inward_px = pattern
                .inward_m
                .iter()
                .map(|d| {
                    let q = camera.project(&pose.to_cam(&(g - out3 * *d)))?;
                    Some(-(q - st.at).dot(&st.outward))
                })
                .collect::<Option<Vec<f64>>>()?;
            // the profile stays where the pattern is all the paint there is
            let q = camera.project(&pose.to_cam(&(g - out3 * pattern.clear_m)))?;
            let reach_px = (-(q - st.at).dot(&st.outward)).clamp(1.0, 6.0);
            Some(TemplateStation {
                station: st,
                inward_px,
                levels: pattern.levels.clone(),
                reach_px,
                marked_by_paint: pattern.marked_by_paint,
            })
        })
        .collect()
}

/// The boundary parameter whose projection is nearest `at` (a few Newton steps on the image
/// distance), metres.
fn locate_on_boundary(
    camera: &Camera,
    pose: &RunwayPose,
    p0: &Vector3<f64>,
    dir: &Vector3<f64>,
    at: &Point2<f64>,
) -> Option<f64> {
    // the plane through the camera centre and the pixel's ray, perpendicular-ish to the image
    // line, meets the 3D line at the point whose projection is the foot of `at`: solve in the
    // camera frame by least squares between the ray and the line (they nearly intersect)
    let ray = alight_geometry::runway::ideal_ray(camera, &camera.undistort_pixel(at)?);
    let a = pose.to_cam(p0);
    let d = pose.rotation * dir;
    // minimise |a + s d - t ray| over (s, t)
    let (dd, dr, rr) = (d.dot(&d), d.dot(&ray), ray.dot(&ray));
    let (ad, ar) = (a.dot(&d), a.dot(&ray));
    let det = dd * rr - dr * dr;
    if det.abs() < 1e-15 {
        return None;
    }
    Some((dr * ar - rr * ad) / det)
}

/// The result of a template measurement.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TemplateFit {
    /// The boundary's position, image pixels.
    pub point: Point2<f64>,
    /// RMS residual of the fit, gray levels.
    pub rms: f64,
    /// Fitted levels by label (outside first), gray levels.
    pub levels: [f64; 4],
}

/// Measures the boundary offset at a template station: the shift `delta` (pixels along the
/// outward normal, within `search_px`) at which the blurred step pattern, with its levels free,
/// fits the profile best, and that fit's RMS residual (gray levels). Transitions farther inward
/// than the profile reaches are left out. `None` when the profile leaves the frame or has no
/// contrast.
pub fn measure_template(
    frame: &GrayImage,
    ts: &TemplateStation,
    sigma_px: f64,
    search_px: f64,
    min_step: f32,
) -> Option<TemplateFit> {
    // the profile reaches `reach_px` inward of the station, where the pattern is all the paint
    // there is (every shift's fit sees every sample, so reaching past it for the inward shifts
    // let the next paint in, the threshold bars beside an edge, for all of them), and at least a
    // pixel inward of the innermost shift
    let st = &ts.station;
    let lo = -ts.reach_px.max(search_px + 1.0);
    let hi = search_px + 2.0 * sigma_px + 1.0;
    // at most six transitions, in fixed buffers: this runs for every station of every frame
    let mut tbuf = [0.0f64; 6];
    let mut nt = 0;
    for &t in ts
        .inward_px
        .iter()
        .filter(|t| **t <= -lo + 2.0 * sigma_px)
        .take(6)
    {
        tbuf[nt] = t;
        nt += 1;
    }
    let labels = &ts.levels[..nt + 1];
    let (f, n) = profile(frame, st, lo, hi)?;
    let steps = (search_px / 0.1).round() as i32;
    let design = Design::new(&tbuf[..nt], labels, lo, sigma_px, n, steps)?;
    let ff: f64 = f[..n].iter().map(|v| v * v).sum();
    let mut best = (f64::INFINITY, None, 0i32);
    let mut sse_at = vec![0.0; (2 * steps + 1) as usize];
    for i in -steps..=steps {
        let (e, factored) = design.fit(&f[..n], ff, i);
        sse_at[(i + steps) as usize] = e;
        if e < best.0 {
            best = (e, Some(factored), i);
        }
    }
    let levels = best.1?.levels(design.m);
    // the boundary's own contrast: outside against the first stretch inside
    let inside = labels.get(1).copied().unwrap_or(0).min(3);
    let mut contrast = (levels[0] - levels[inside]).abs();
    if ts.marked_by_paint {
        if let Some(&next) = labels.get(2) {
            contrast = contrast.max((levels[inside] - levels[next.min(3)]).abs());
        }
    }
    if contrast < min_step as f64 {
        return None;
    }
    let delta = best.2 as f64 * 0.1 + 0.1 * vertex_offset(&sse_at, (best.2 + steps) as usize);
    Some(TemplateFit {
        point: st.at + st.outward * delta,
        rms: (best.0 / n as f64).sqrt(),
        levels,
    })
}

/// The profile across station `st`: gray levels at half-pixel steps along its outward normal
/// from `lo` to `hi` pixels (at most 96 of them), and how many; `None` when it leaves the frame.
fn profile(frame: &GrayImage, st: &Station, lo: f64, hi: f64) -> Option<([f64; 96], usize)> {
    let mut n = 0;
    let mut f = [0.0f64; 96];
    while n < 96 {
        let si = lo + n as f64 * 0.5;
        if si > hi {
            break;
        }
        let q = st.at + st.outward * si;
        f[n] = bilinear(frame, q.x, q.y)? as f64;
        n += 1;
    }
    Some((f, n))
}

/// The offset of the parabola's vertex through `sse[i - 1..=i + 1]` from `i`, in steps (within
/// half a step); 0 at either end or where the three are not convex.
fn vertex_offset(sse: &[f64], i: usize) -> f64 {
    if i == 0 || i + 1 >= sse.len() {
        return 0.0;
    }
    let (l, c, r) = (sse[i - 1], sse[i], sse[i + 1]);
    let den = l - 2.0 * c + r;
    if den > 1e-12 {
        (0.5 * (l - r) / den).clamp(-0.5, 0.5)
    } else {
        0.0
    }
}

/// The template's design over a profile of `n` samples: the blurred step pattern's rows for
/// every table index, and their running normal-matrix sums, so that each shift's least-squares
/// fit of the levels is a difference and a 4x4 factorisation.
///
/// Shifts are tenths of a pixel and samples half pixels apart, so every argument of the CDF is
/// `lo + t_j + 0.1 g` for an integer g: one table per transition instead of an erf per sample,
/// shift and transition. Stretch j lies between transitions j-1 (outer) and j (inner); its
/// blurred indicator is the difference of their CDFs, the outside open-ended. A sample's row of
/// the design matrix depends on its table index g alone, so each g's row, and the products of
/// its entries that the normal equations sum, are worked out once rather than at every shift.
/// A shift's normal matrix sums those products over rows g = 5 i + c of the samples i (c the
/// shift's offset): rows of one residue mod 5, consecutive, so running sums along each residue
/// (`running[r * per + j]`: rows r, r + 5, ... before the j-th) give every shift's matrix as one
/// difference instead of n sums.
struct Design {
    rows: Vec<[f64; 4]>,
    running: Vec<[f64; 10]>,
    per: usize,
    /// Levels fitted (distinct labels, at most 4).
    m: usize,
    /// Table index of the first shift's first sample, less its residue.
    g0: i32,
    n: usize,
}

impl Design {
    /// The design for transitions `trans` (pixels inward) with `labels` the level of each
    /// stretch (outside first), samples from `lo` pixels, blur `sigma_px`, shifts of
    /// `-steps..=steps` tenths; `None` for a search wider than the tables hold (over 8 px).
    fn new(
        trans: &[f64],
        labels: &[usize],
        lo: f64,
        sigma_px: f64,
        n: usize,
        steps: i32,
    ) -> Option<Self> {
        const GMAX: usize = 640;
        let m = labels.iter().max().map_or(1, |l| l + 1).min(4);
        let g0 = -steps;
        let glen = (5 * (n as i32 - 1) + 2 * steps + 1).max(1) as usize;
        if glen > GMAX {
            return None;
        }
        // one table per transition, `glen` long, side by side
        let tables: Vec<f64> = trans
            .iter()
            .flat_map(|t| {
                (0..glen).map(move |g| phi((lo + t + 0.1 * (g as i32 + g0) as f64) / sigma_px))
            })
            .collect();
        let per = glen.div_ceil(5) + 1;
        let mut running = vec![[0.0f64; 10]; 5 * per];
        let mut rows = Vec::with_capacity(glen);
        for g in 0..glen {
            let cdf = |j: usize| tables[j * glen + g];
            let mut row = [0.0f64; 4];
            for (j, &l) in labels.iter().enumerate() {
                // outward is +s: the outside stretch is where s > delta
                let ind = if j == 0 {
                    cdf(0)
                } else {
                    let inner_edge = if j < trans.len() { cdf(j) } else { 1.0 };
                    inner_edge - cdf(j - 1)
                };
                row[l.min(3)] += ind;
            }
            let at = (g % 5) * per + g / 5;
            let mut acc = running[at];
            let mut q = 0;
            for a in 0..m {
                for b in a..m {
                    acc[q] += row[a] * row[b];
                    q += 1;
                }
            }
            running[at + 1] = acc;
            rows.push(row);
        }
        Some(Design {
            rows,
            running,
            per,
            m,
            g0,
            n,
        })
    }

    /// The fit at shift `k` tenths of the profile `f` (`ff` its sum of squares): the residual
    /// sum of squares and the factored normal equations. The levels are L^-T y, and since
    /// L y = A^T f the residual sum of squares f.f - x.(A^T f) is f.f - y.y, so the levels are
    /// solved for at the best shift alone.
    // indexed loops: as iterators over the rows this inner loop ran about 30% slower
    #[allow(clippy::needless_range_loop)]
    fn fit(&self, f: &[f64], ff: f64, k: i32) -> (f64, Factored) {
        let m = self.m;
        let mut ata = [[0.0f64; 4]; 4];
        let mut atb = [0.0f64; 4];
        // s_i - delta + t_j = lo + t_j + 0.1 (5 i - k): table index 5 i + c
        let c = (-k - self.g0) as usize;
        for (i, fi) in f.iter().enumerate() {
            let row = &self.rows[5 * i + c];
            for a in 0..m {
                atb[a] += row[a] * fi;
            }
        }
        let (r, j0) = (c % 5, c / 5);
        let first = &self.running[r * self.per + j0];
        let last = &self.running[r * self.per + j0 + self.n];
        let mut q = 0;
        for a in 0..m {
            for b in a..m {
                ata[a][b] = last[q] - first[q];
                q += 1;
            }
            // a small ridge: a level no sample sees stays at 0 instead of making A singular
            ata[a][a] += 1e-6;
        }
        let factored = Factored::new(&ata, &atb, m);
        let yy: f64 = factored.y[..m].iter().map(|v| v * v).sum();
        ((ff - yy).max(0.0), factored)
    }
}

/// The Cholesky factor `L` of a symmetric positive definite system of at most 4 unknowns and
/// the forward solution `y` of `L y = b`.
#[derive(Clone, Copy, Debug)]
struct Factored {
    l: [[f64; 4]; 4],
    y: [f64; 4],
}

impl Factored {
    /// Factors the leading `m` x `m` block of `a` (its upper triangle is read). A pivot that is
    /// not positive (a level no sample sees, within rounding) leaves its unknown at 0.
    fn new(a: &[[f64; 4]; 4], b: &[f64; 4], m: usize) -> Self {
        let mut l = [[0.0f64; 4]; 4];
        let mut y = [0.0f64; 4];
        for i in 0..m {
            let d = a[i][i] - (0..i).map(|k| l[i][k] * l[i][k]).sum::<f64>();
            if d <= 1e-300 {
                continue;
            }
            let lii = d.sqrt();
            l[i][i] = lii;
            for j in i + 1..m {
                l[j][i] = (a[i][j] - (0..i).map(|k| l[j][k] * l[i][k]).sum::<f64>()) / lii;
            }
            y[i] = (b[i] - (0..i).map(|k| l[i][k] * y[k]).sum::<f64>()) / lii;
        }
        Factored { l, y }
    }

    /// The solution `x` of `L^T x = y`, the system's unknowns.
    fn levels(&self, m: usize) -> [f64; 4] {
        let mut x = [0.0f64; 4];
        for i in (0..m).rev() {
            if self.l[i][i] > 0.0 {
                let v = self.y[i] - (i + 1..m).map(|k| self.l[k][i] * x[k]).sum::<f64>();
                x[i] = v / self.l[i][i];
            }
        }
        x
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix4, Vector4};
    use rand::{Rng, SeedableRng};

    /// The factored solve against nalgebra's Cholesky on random positive definite systems of
    /// 1 to 4 unknowns: the same unknowns, and y.y = x.b (the residual's shortcut).
    #[test]
    fn the_factored_solve_is_nalgebra_s_cholesky() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        for _ in 0..500 {
            let m = rng.random_range(1..=4);
            let g = Matrix4::from_fn(|_, _| rng.random_range(-1.0..1.0));
            let mut a = g * g.transpose() + Matrix4::identity() * 1e-3;
            let mut b = Vector4::from_fn(|_, _| rng.random_range(-50.0..50.0));
            for i in m..4 {
                b[i] = 0.0;
                for j in 0..4 {
                    let v = if i == j { 1.0 } else { 0.0 };
                    a[(i, j)] = v;
                    a[(j, i)] = v;
                }
            }
            let rows: [[f64; 4]; 4] = std::array::from_fn(|i| std::array::from_fn(|j| a[(i, j)]));
            let f = Factored::new(&rows, &std::array::from_fn(|i| b[i]), m);
            let x = f.levels(m);
            let want = a.cholesky().unwrap().solve(&b);
            for i in 0..m {
                assert!(
                    (x[i] - want[i]).abs() <= 1e-7 * want.amax().max(1.0),
                    "{x:?} {want}"
                );
            }
            let yy: f64 = f.y.iter().map(|v| v * v).sum();
            let xb: f64 = (0..m).map(|i| want[i] * b[i]).sum();
            assert!((yy - xb).abs() <= 1e-7 * xb.abs().max(1.0), "{yy} {xb}");
        }
    }
}
