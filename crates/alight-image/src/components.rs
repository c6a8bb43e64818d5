//! Connected components of a binary image (non-zero = foreground), 4- or 8-connected, with stats.
//!
//! Algorithm: run-length two-pass labelling. Each row is split into runs of foreground; a run is
//! joined (union-find, the smaller index as root) with the runs of the row above that touch it
//! (overlap for 4-connectivity, overlap or diagonal contact for 8). Labels `1..=n` are numbered in
//! raster order of each component's first pixel (the order `imageproc` and OpenCV's scan-based
//! labelling give); 0 is the background. Stats come from the runs, so labelling and stats are one
//! pass over the pixels. Matches OpenCV's `connectedComponentsWithStats` (tested against fixtures).

use crate::{check_same_size, error::invalid, GrayImage, ImageError};

/// Pixel connectivity.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Connectivity {
    /// Edge neighbours only.
    Four,
    /// Edge and corner neighbours.
    Eight,
}

/// Statistics of one component; coordinates in pixels, image frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ComponentStats {
    /// Label, `1..=n`.
    pub label: u32,
    /// Number of pixels.
    pub area_px: u32,
    /// Leftmost column.
    pub left: u32,
    /// Topmost row.
    pub top: u32,
    /// Bounding-box width, pixels.
    pub width: u32,
    /// Bounding-box height, pixels.
    pub height: u32,
    /// Centroid `(u, v)`, pixels (mean of pixel centres).
    pub centroid: (f64, f64),
}

#[derive(Clone, Copy)]
struct Run {
    y: u32,
    x0: u32,
    x1: u32, // exclusive
}

/// Labeller owning its run and union-find buffers.
#[derive(Default)]
pub struct Components {
    runs: Vec<Run>,
    parent: Vec<u32>,
    run_label: Vec<u32>,
    stats: Vec<ComponentStats>,
    sums: Vec<(f64, f64)>,
}

fn find(parent: &mut [u32], mut i: u32) -> u32 {
    while parent[i as usize] != i {
        let p = parent[i as usize];
        parent[i as usize] = parent[p as usize];
        i = p;
    }
    i
}

impl Components {
    /// An empty labeller (buffers grow to the largest image seen and are reused).
    pub fn new() -> Self {
        Self::default()
    }

    /// Labels `src`; returns the components' stats, in label order.
    pub fn label(&mut self, src: &GrayImage, conn: Connectivity) -> &[ComponentStats] {
        self.join_runs(src, conn);
        self.resolve();
        &self.stats
    }

    /// The runs of set pixels, row by row, each joined (union-find) with the runs of the row
    /// above that touch it under `conn`.
    fn join_runs(&mut self, src: &GrayImage, conn: Connectivity) {
        let (w, h) = (src.width(), src.height());
        self.runs.clear();
        self.parent.clear();
        let s = src.as_raw();
        let touch = if conn == Connectivity::Eight { 1 } else { 0 };
        let mut prev_start = 0usize;
        for y in 0..h {
            let row = &s[(y * w) as usize..((y + 1) * w) as usize];
            let cur_start = self.runs.len();
            let mut x = 0u32;
            while x < w {
                if row[x as usize] == 0 {
                    x += 1;
                    continue;
                }
                let x0 = x;
                while x < w && row[x as usize] != 0 {
                    x += 1;
                }
                self.runs.push(Run { y, x0, x1: x });
                self.parent.push((self.runs.len() - 1) as u32);
            }
            // join with the previous row's runs (two pointers over both sorted run lists)
            let (mut i, mut j) = (prev_start, cur_start);
            let cur_end = self.runs.len();
            while i < cur_start && j < cur_end {
                let (a, b) = (self.runs[i], self.runs[j]);
                if a.x0 < b.x1 + touch && b.x0 < a.x1 + touch {
                    let (ra, rb) = (
                        find(&mut self.parent, i as u32),
                        find(&mut self.parent, j as u32),
                    );
                    if ra != rb {
                        let (lo, hi) = (ra.min(rb), ra.max(rb));
                        self.parent[hi as usize] = lo;
                    }
                }
                if a.x1 < b.x1 {
                    i += 1;
                } else {
                    j += 1;
                }
            }
            prev_start = cur_start;
        }
    }

    /// Each run's label, and each component's statistics.
    fn resolve(&mut self) {
        // labels in order of roots (root = first run of the component in raster order)
        self.run_label.clear();
        self.run_label.resize(self.runs.len(), 0);
        self.stats.clear();
        self.sums.clear();
        for r in 0..self.runs.len() {
            let root = find(&mut self.parent, r as u32) as usize;
            let label = if root == r {
                let run = self.runs[r];
                self.stats.push(ComponentStats {
                    label: self.stats.len() as u32 + 1,
                    area_px: 0,
                    left: run.x0,
                    top: run.y,
                    width: 0,
                    height: 0,
                    centroid: (0.0, 0.0),
                });
                self.sums.push((0.0, 0.0));
                self.stats.len() as u32
            } else {
                self.run_label[root]
            };
            self.run_label[r] = label;
            let run = self.runs[r];
            let st = &mut self.stats[label as usize - 1];
            let len = run.x1 - run.x0;
            let right = (st.left + st.width).max(run.x1);
            let bottom = run.y + 1;
            st.left = st.left.min(run.x0);
            st.width = right - st.left;
            st.height = bottom - st.top;
            st.area_px += len;
            let sum = &mut self.sums[label as usize - 1];
            sum.0 += len as f64 * (run.x0 + run.x1 - 1) as f64 / 2.0;
            sum.1 += len as f64 * run.y as f64;
        }
        for (st, sum) in self.stats.iter_mut().zip(&self.sums) {
            st.centroid = (sum.0 / st.area_px as f64, sum.1 / st.area_px as f64);
        }
    }

    /// The stats of the last [`Components::label`] call.
    pub fn stats(&self) -> &[ComponentStats] {
        &self.stats
    }

    /// Writes the label image of the last call into `labels` (row-major, `width * height`).
    ///
    /// # Errors
    /// [`ImageError::InvalidParameter`] when `labels` has the wrong length.
    pub fn write_labels(
        &self,
        labels: &mut [u32],
        width: u32,
        height: u32,
    ) -> Result<(), ImageError> {
        if labels.len() != width as usize * height as usize {
            return Err(invalid(
                "labels",
                format!("length {} is not {width}x{height}", labels.len()),
            ));
        }
        labels.fill(0);
        for (run, &l) in self.runs.iter().zip(&self.run_label) {
            let o = (run.y * width) as usize;
            labels[o + run.x0 as usize..o + run.x1 as usize].fill(l);
        }
        Ok(())
    }

    /// Writes 255 into `dst` for the pixels of the components `keep` accepts, 0 elsewhere.
    ///
    /// # Errors
    /// [`ImageError::InvalidParameter`] when `dst` is not the labelled image's size.
    pub fn write_mask(
        &self,
        dst: &mut GrayImage,
        mut keep: impl FnMut(&ComponentStats) -> bool,
    ) -> Result<(), ImageError> {
        let w = dst.width();
        let kept: Vec<bool> = self.stats.iter().map(&mut keep).collect();
        let d: &mut [u8] = dst.as_mut();
        d.fill(0);
        for (run, &l) in self.runs.iter().zip(&self.run_label) {
            if kept[l as usize - 1] {
                let o = (run.y * w) as usize;
                let (a, b) = (o + run.x0 as usize, o + run.x1 as usize);
                if b > d.len() {
                    return Err(invalid("dst", "smaller than the labelled image"));
                }
                d[a..b].fill(255);
            }
        }
        Ok(())
    }

    /// Binary moments of component `label` of the last call (every pixel weighs 1).
    pub fn moments(&self, label: u32) -> crate::moments::Moments {
        let mut acc = crate::moments::MomentAccumulator::default();
        for (run, &l) in self.runs.iter().zip(&self.run_label) {
            if l == label {
                acc.add_run(run.y, run.x0, run.x1);
            }
        }
        acc.finish()
    }

    /// Calls `f(u, v)` for every pixel of component `label` of the last call, in raster order.
    pub fn for_each_pixel(&self, label: u32, mut f: impl FnMut(u32, u32)) {
        for (run, &l) in self.runs.iter().zip(&self.run_label) {
            if l == label {
                for x in run.x0..run.x1 {
                    f(x, run.y);
                }
            }
        }
    }
}

/// Keeps only the components whose area is in `[min_area_px, max_area_px]` (small-region removal).
///
/// # Errors
/// [`ImageError::SizeMismatch`].
pub fn remove_regions_outside_area(
    src: &GrayImage,
    dst: &mut GrayImage,
    conn: Connectivity,
    min_area_px: u32,
    max_area_px: u32,
) -> Result<(), ImageError> {
    check_same_size(src, dst, "region filter output")?;
    let mut c = Components::new();
    c.label(src, conn);
    c.write_mask(dst, |s| (min_area_px..=max_area_px).contains(&s.area_px))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn canonical(labels: &[u32]) -> Vec<u32> {
        // relabel by first appearance so two labellings compare equal up to numbering
        let mut map = std::collections::HashMap::new();
        labels
            .iter()
            .map(|&l| {
                if l == 0 {
                    0
                } else {
                    let n = map.len() as u32 + 1;
                    *map.entry(l).or_insert(n)
                }
            })
            .collect()
    }

    fn check_against_imageproc(src: &GrayImage, conn: Connectivity) {
        let mut c = Components::new();
        let stats = c.label(src, conn).to_vec();
        let mut labels = vec![0u32; (src.width() * src.height()) as usize];
        c.write_labels(&mut labels, src.width(), src.height())
            .unwrap();
        let ip_conn = match conn {
            Connectivity::Four => imageproc::region_labelling::Connectivity::Four,
            Connectivity::Eight => imageproc::region_labelling::Connectivity::Eight,
        };
        let theirs =
            imageproc::region_labelling::connected_components(src, ip_conn, image::Luma([0u8]));
        assert_eq!(canonical(&labels), canonical(theirs.as_raw()));
        assert_eq!(
            canonical(&labels),
            labels,
            "labels are in raster order of first pixel"
        );
        // stats against a direct count
        for s in &stats {
            let pts: Vec<(u32, u32)> = (0..labels.len())
                .filter(|&i| labels[i] == s.label)
                .map(|i| (i as u32 % src.width(), i as u32 / src.width()))
                .collect();
            assert_eq!(s.area_px as usize, pts.len());
            let minx = pts.iter().map(|p| p.0).min().unwrap();
            let maxx = pts.iter().map(|p| p.0).max().unwrap();
            let miny = pts.iter().map(|p| p.1).min().unwrap();
            let maxy = pts.iter().map(|p| p.1).max().unwrap();
            assert_eq!(
                (s.left, s.top, s.width, s.height),
                (minx, miny, maxx - minx + 1, maxy - miny + 1)
            );
            let cx = pts.iter().map(|p| p.0 as f64).sum::<f64>() / pts.len() as f64;
            let cy = pts.iter().map(|p| p.1 as f64).sum::<f64>() / pts.len() as f64;
            assert!((s.centroid.0 - cx).abs() < 1e-9 && (s.centroid.1 - cy).abs() < 1e-9);
        }
    }

    #[test]
    fn diagonal_pixels_join_only_in_eight() {
        let src = GrayImage::from_raw(3, 3, vec![255, 0, 0, 0, 255, 0, 0, 0, 255]).unwrap();
        let mut c = Components::new();
        assert_eq!(c.label(&src, Connectivity::Four).len(), 3);
        assert_eq!(c.label(&src, Connectivity::Eight).len(), 1);
        assert_eq!(c.label(&GrayImage::new(0, 0), Connectivity::Eight).len(), 0);
        assert_eq!(c.label(&GrayImage::new(5, 5), Connectivity::Eight).len(), 0);
        let one = GrayImage::from_pixel(1, 1, image::Luma([9]));
        let s = c.label(&one, Connectivity::Eight);
        assert_eq!(
            (s.len(), s[0].area_px, s[0].width, s[0].height),
            (1, 1, 1, 1)
        );
        let full = GrayImage::from_pixel(4, 1, image::Luma([1]));
        let s = c.label(&full, Connectivity::Four);
        assert_eq!((s.len(), s[0].area_px, s[0].centroid), (1, 4, (1.5, 0.0)));
    }

    #[test]
    fn u_shape_merges_late() {
        // Two arms that meet only at the bottom: the union must relabel the second arm.
        let rows = ["X.X.X", "X.X.X", "XXX.X", "X...X", "XXXXX"];
        let src = GrayImage::from_fn(5, 5, |x, y| {
            image::Luma([if rows[y as usize].as_bytes()[x as usize] == b'X' {
                255
            } else {
                0
            }])
        });
        let mut c = Components::new();
        assert_eq!(c.label(&src, Connectivity::Four).len(), 1);
        check_against_imageproc(&src, Connectivity::Four);
    }

    #[test]
    fn area_filter_removes_small_and_large() {
        let mut src = GrayImage::new(20, 10);
        for (x, y) in [(1, 1), (5, 5), (6, 5), (5, 6), (6, 6)] {
            src.put_pixel(x, y, image::Luma([255]));
        }
        for x in 10..20 {
            for y in 0..10 {
                src.put_pixel(x, y, image::Luma([255]));
            }
        }
        let mut dst = GrayImage::new(20, 10);
        remove_regions_outside_area(&src, &mut dst, Connectivity::Eight, 2, 50).unwrap();
        let on: Vec<(u32, u32)> = dst
            .enumerate_pixels()
            .filter(|p| p.2[0] == 255)
            .map(|p| (p.0, p.1))
            .collect();
        assert_eq!(on, vec![(5, 5), (6, 5), (5, 6), (6, 6)]);
    }

    proptest! {
        #[test]
        // from 2x2: imageproc 0.25's labeller panics on a 1x1 foreground image (ours: see edge cases)
        fn prop_matches_imageproc(w in 2u32..40, h in 2u32..30, seed in any::<u64>(), density in 1u64..9, eight in any::<bool>()) {
            let mut s = seed | 1;
            let src = GrayImage::from_fn(w, h, |_, _| {
                s ^= s << 13; s ^= s >> 7; s ^= s << 17;
                image::Luma([if s % 10 < density { 255 } else { 0 }])
            });
            check_against_imageproc(&src, if eight { Connectivity::Eight } else { Connectivity::Four });
        }
    }
}
