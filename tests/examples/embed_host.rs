//! An engine of its own embedding psurf-core: renders its fog scene with
//! 3-planes and writes `embed_host.ppm`.
//!
//! `cargo run --release -p psurf-tests --example embed_host`

use psurf_tests::embed::{demo, render_pass};
use std::io::Write;

fn main() {
    let (w, h) = (160, 120);
    let (host, scene) = demo(w, h);
    let passes = 2;
    let mut sum = vec![[0.0f64; 3]; (w * h) as usize];
    for p in 0..passes {
        let img = render_pass(&host, &scene, "3-planes", 2000, 2, 8, p, 2);
        for (s, px) in sum.iter_mut().zip(&img) {
            for c in 0..3 {
                s[c] += px[c] as f64 / passes as f64;
            }
        }
    }
    let mean: f64 = sum.iter().flatten().sum::<f64>() / (3 * sum.len()) as f64;
    println!("rendered {w}x{h}, {passes} passes of 2000 photon paths; image mean {mean:.5}");
    let mut out = std::io::BufWriter::new(std::fs::File::create("embed_host.ppm").expect("create embed_host.ppm"));
    write!(out, "P6\n{w} {h}\n255\n").unwrap();
    for p in &sum {
        for c in p {
            let v = (c.max(0.0) * 4.0).powf(1.0 / 2.2).min(1.0);
            out.write_all(&[(v * 255.0 + 0.5) as u8]).unwrap();
        }
    }
    println!("wrote embed_host.ppm");
}
