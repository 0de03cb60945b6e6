//! Runs `scenarios/paper.toml` N times without recording (default 1), for profiling:
//! `valgrind --tool=callgrind target/release/examples/paper_loop`.

fn main() {
    let n: u32 = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(1);
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/paper.toml");
    let sc = match scenario::Scenario::load(&path, &[]) {
        Ok(sc) => sc,
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(2);
        }
    };
    let mut worst: f64 = 0.0;
    for _ in 0..n {
        let out = scenario::run(&sc, &mut ());
        worst = worst.max(out.summary.final_abs_error[1]);
    }
    println!("{n} runs, worst final |e2| = {worst:.6} px");
}
