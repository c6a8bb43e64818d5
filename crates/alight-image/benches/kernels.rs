//! Criterion benchmarks of every kernel at 360x240, 720x480 and 1280x720, one thread, buffers
//! allocated outside the timed loop; imageproc's version beside ours where it has one.
//! `tools/opencv_bench.py` times OpenCV (single thread) on the same synthetic frames.

use alight_image::{
    border::Border,
    canny::{Canny, CannyParams},
    components::{Components, Connectivity},
    gaussian::{Axis, GaussianParams, Separable},
    hough::{
        probabilistic_segments, HoughAccumulator, HoughParams, PeakParams, ProbabilisticParams,
    },
    line_masks::{line_response, LineMask},
    median::median_filter,
    moments::Moments,
    morphology::{Element, Morphology},
    sobel::sobel,
    threshold::{otsu_level, threshold_binary, AdaptiveMean},
    Gray16, GrayF32, GrayImage,
};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use std::time::Duration;

const SIZES: [(u32, u32); 3] = [(360, 240), (720, 480), (1280, 720)];

/// The same synthetic frame as tools/opencv_bench.py: shading, shapes, hashed noise.
fn frame(w: u32, h: u32) -> GrayImage {
    GrayImage::from_fn(w, h, |x, y| {
        let (fx, fy) = (x as f64, y as f64);
        let mut v = 90.0 + 40.0 * (fx / 23.0).sin() * (fy / 17.0).cos() + 0.1 * fx;
        if (w / 10..w * 35 / 100).contains(&x) && (h / 5..h * 7 / 10).contains(&y) {
            v = 220.0;
        }
        let (dx, dy) = (fx - w as f64 * 0.65, fy - h as f64 * 0.45);
        if dx * dx + dy * dy < (h as f64 * 0.2).powi(2) {
            v = 30.0;
        }
        let mut s = (x as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
            ^ (y as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F);
        s ^= s >> 29;
        s = s.wrapping_mul(0xBF58_476D_1CE4_E5B9);
        v += ((s >> 40) % 25) as f64 - 12.0;
        image::Luma([v.clamp(0.0, 255.0) as u8])
    })
}

fn kernels(c: &mut Criterion) {
    let mut g = c.benchmark_group("kernels");
    g.warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_millis(1500))
        .sample_size(20);
    for (w, h) in SIZES {
        let src = frame(w, h);
        let id = |name: &str| BenchmarkId::new(name, format!("{w}x{h}"));
        g.throughput(Throughput::Elements((w * h) as u64));
        let mut dst = GrayImage::new(w, h);
        for k in [3u32, 5] {
            g.bench_function(id(&format!("median{k}")), |b| {
                b.iter(|| median_filter(&src, &mut dst, k).unwrap())
            });
        }
        g.bench_function(id("median5_imageproc"), |b| {
            b.iter(|| imageproc::filter::median_filter(&src, 2, 2))
        });
        let mut gauss = Separable::gaussian(&GaussianParams {
            sigma_px: 1.5,
            radius_px: Some(5),
        })
        .unwrap();
        g.bench_function(id("gaussian_s1.5"), |b| {
            b.iter(|| gauss.apply_u8(&src, &mut dst).unwrap())
        });
        g.bench_function(id("gaussian_s1.5_imageproc"), |b| {
            b.iter(|| imageproc::filter::gaussian_blur_f32(&src, 1.5))
        });
        let mut dog = Separable::gaussian_derivative(
            &GaussianParams {
                sigma_px: 1.5,
                radius_px: None,
            },
            Axis::V,
        )
        .unwrap();
        let mut f = GrayF32::new(w, h);
        g.bench_function(id("dog_v_s1.5"), |b| {
            b.iter(|| dog.apply_f32(&src, &mut f).unwrap())
        });
        let (mut gx, mut gy) = (Gray16::new(w, h), Gray16::new(w, h));
        g.bench_function(id("sobel"), |b| {
            b.iter(|| sobel(&src, &mut gx, &mut gy, Border::Reflect101).unwrap())
        });
        g.bench_function(id("sobel_imageproc"), |b| {
            b.iter(|| {
                (
                    imageproc::gradients::horizontal_sobel(&src),
                    imageproc::gradients::vertical_sobel(&src),
                )
            })
        });
        let mut canny = Canny::new(w, h);
        let cp = CannyParams::default();
        g.bench_function(id("canny"), |b| {
            b.iter(|| canny.detect(&src, &mut dst, &cp).unwrap())
        });
        g.bench_function(id("canny_imageproc"), |b| {
            b.iter(|| imageproc::edges::canny(&src, 50.0, 150.0))
        });
        g.bench_function(id("otsu"), |b| b.iter(|| otsu_level(&src).unwrap()));
        g.bench_function(id("threshold"), |b| {
            b.iter(|| threshold_binary(&src, &mut dst, 128, 255).unwrap())
        });
        let mut am = AdaptiveMean::new(w, h);
        g.bench_function(id("adaptive_mean11"), |b| {
            b.iter(|| am.apply(&src, &mut dst, 11, 5.0, 255).unwrap())
        });
        let mut m = Morphology::new(w, h);
        g.bench_function(id("dilate_rect3"), |b| {
            b.iter(|| {
                m.dilate(
                    &src,
                    &mut dst,
                    Element::Rect {
                        width: 3,
                        height: 3,
                    },
                )
                .unwrap()
            })
        });
        g.bench_function(id("erode_cross5"), |b| {
            b.iter(|| {
                m.erode(
                    &src,
                    &mut dst,
                    Element::Cross {
                        width: 5,
                        height: 5,
                    },
                )
                .unwrap()
            })
        });
        g.bench_function(id("dilate_rect3_imageproc"), |b| {
            b.iter(|| {
                imageproc::morphology::grayscale_dilate(
                    &src,
                    &imageproc::morphology::Mask::square(1),
                )
            })
        });
        let mut bin = GrayImage::new(w, h);
        threshold_binary(&src, &mut bin, otsu_level(&src).unwrap(), 255).unwrap();
        let mut comps = Components::new();
        g.bench_function(id("components8"), |b| {
            b.iter(|| comps.label(&bin, Connectivity::Eight).len())
        });
        g.bench_function(id("components8_imageproc"), |b| {
            b.iter(|| {
                imageproc::region_labelling::connected_components(
                    &bin,
                    imageproc::region_labelling::Connectivity::Eight,
                    image::Luma([0u8]),
                )
            })
        });
        g.bench_function(id("moments_binary"), |b| {
            b.iter(|| Moments::of_image(&bin, true).hu())
        });
        let mut r16 = Gray16::new(w, h);
        g.bench_function(id("line_mask_vertical"), |b| {
            b.iter(|| line_response(&src, &mut r16, LineMask::Vertical).unwrap())
        });
        let mut edges = GrayImage::new(w, h);
        canny.detect(&src, &mut edges, &cp).unwrap();
        let mut acc = HoughAccumulator::new(HoughParams::default(), w, h).unwrap();
        let pp = PeakParams::default();
        g.bench_function(id("hough_standard"), |b| {
            b.iter(|| {
                acc.clear();
                acc.accumulate(&edges).unwrap();
                acc.peaks(&pp).len()
            })
        });
        let prob = ProbabilisticParams {
            hough: HoughParams::default(),
            min_votes: 50,
            min_length_px: 30.0,
            max_gap_px: 5.0,
            seed: 1,
        };
        g.bench_function(id("hough_probabilistic"), |b| {
            b.iter(|| probabilistic_segments(&edges, &prob).unwrap().len())
        });
    }
    g.finish();
}

criterion_group!(benches, kernels);
criterion_main!(benches);
