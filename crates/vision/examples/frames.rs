//! Renders and tracks N frames, for callgrind: `frames MODE N` with MODE one of
//! `track-roi` (tracking only, ρ = 5.7 px, σ_r = 3), `track-roi-20` (ρ = 20 px),
//! `full` (render the full 1024 × 1024 sensor without noise and track),
//! `full-noise` (with σ_r = 3), `region` (render the search region with noise and track).
//! Instructions per frame = (count at N₂ − count at N₁)/(N₂ − N₁).

use vision::{RenderConfig, Renderer, Tracker, TrackerConfig};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let mode = args.get(1).map_or("track-roi", String::as_str);
    let n: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(100);
    let radius = if mode == "track-roi-20" { 20.0 } else { 5.695 };
    let noise = if mode == "full" { 0.0 } else { 3.0 };
    let config = RenderConfig {
        radius,
        read_noise: noise,
        seed: 7,
        ..RenderConfig::default()
    };
    let mut r = Renderer::new(config).expect("valid config");
    let mut img = r.new_image();
    let y = [512.3, 498.6];
    r.render(0, y, [0.0; 2], img.full(), &mut img)
        .expect("render");
    let mut t = Tracker::new(TrackerConfig::default(), 1024, 1024).expect("tracker");
    t.start(&img, y).expect("start");
    let mut sum = 0.0;
    for k in 1..=n {
        match mode {
            "full" | "full-noise" => r
                .render(k, y, [30.0, -20.0], img.full(), &mut img)
                .expect("render"),
            "region" => {
                let region = t.next_search_region();
                r.render(k, y, [30.0, -20.0], region, &mut img)
                    .expect("render")
            }
            _ => {}
        }
        sum += t.track(&img).expect("track").centroid[0];
    }
    println!("{mode}: {n} frames, mean u {:.4}", sum / n as f64);
}
