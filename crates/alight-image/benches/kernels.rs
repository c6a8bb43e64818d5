//! Criterion benchmarks of every kernel at 360x240, 720x480 and 1280x720, one thread, buffers
//! allocated outside the timed loop (`alight_image::suite`); imageproc's version beside ours where it has one.
//! `tools/opencv_bench.py` times OpenCV (single thread) on the same synthetic frames.

use alight_image::suite::{self, Inputs};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use std::time::Duration;

const SIZES: [(u32, u32); 3] = [(360, 240), (720, 480), (1280, 720)];

fn kernels(c: &mut Criterion) {
    let mut g = c.benchmark_group("kernels");
    g.warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_millis(1500))
        .sample_size(20);
    for (w, h) in SIZES {
        let src = suite::synthetic_frame(w, h);
        let inputs = Inputs::of(src.clone()).unwrap();
        let id = |name: &str| BenchmarkId::new(name, format!("{w}x{h}"));
        g.throughput(Throughput::Elements((w * h) as u64));
        for k in suite::kernels() {
            let mut run = (k.make)(w, h).unwrap();
            g.bench_function(id(k.name), |b| b.iter(|| run(&inputs).unwrap()));
        }
        // imageproc's version beside ours where it has one
        g.bench_function(id("median5_imageproc"), |b| {
            b.iter(|| imageproc::filter::median_filter(&src, 2, 2))
        });
        g.bench_function(id("gaussian_s1.5_imageproc"), |b| {
            b.iter(|| imageproc::filter::gaussian_blur_f32(&src, 1.5))
        });
        g.bench_function(id("sobel_imageproc"), |b| {
            b.iter(|| {
                (
                    imageproc::gradients::horizontal_sobel(&src),
                    imageproc::gradients::vertical_sobel(&src),
                )
            })
        });
        g.bench_function(id("canny_imageproc"), |b| {
            b.iter(|| imageproc::edges::canny(&src, 50.0, 150.0))
        });
        g.bench_function(id("dilate_rect3_imageproc"), |b| {
            b.iter(|| {
                imageproc::morphology::grayscale_dilate(
                    &src,
                    &imageproc::morphology::Mask::square(1),
                )
            })
        });
        g.bench_function(id("components8_imageproc"), |b| {
            b.iter(|| {
                imageproc::region_labelling::connected_components(
                    &inputs.binary,
                    imageproc::region_labelling::Connectivity::Eight,
                    image::Luma([0u8]),
                )
            })
        });
    }
    g.finish();
}

criterion_group!(benches, kernels);
criterion_main!(benches);
