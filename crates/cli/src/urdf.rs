//! `amca scenario`: the default scenario, or (`--from-urdf`) a scenario for a two-joint
//! chain of a URDF arm (`urdf_arm`, docs/urdf.md).

use crate::Failure;
use clap::Args;
use std::path::PathBuf;

/// `amca scenario [--from-urdf FILE --joints J1,J2 …]`.
#[derive(Args, Debug)]
pub struct ScenarioArgs {
    /// Import the arm from this URDF (the chain J1 → J2 → tip; every other joint locked).
    #[arg(long, value_name = "FILE")]
    from_urdf: Option<PathBuf>,
    /// The shoulder and elbow joints, by name: J1,J2 (J2 below J1 in the tree).
    #[arg(
        long,
        value_name = "J1,J2",
        value_delimiter = ',',
        requires = "from_urdf"
    )]
    joints: Vec<String>,
    /// The link the camera sees (default: the one deepest link below J2).
    #[arg(long, value_name = "LINK", requires = "from_urdf")]
    tip: Option<String>,
    /// Lock a joint at a value (rad, or m for a prismatic joint); others lock at 0.
    #[arg(long = "lock", value_name = "JOINT=VALUE", requires = "from_urdf")]
    lock: Vec<String>,
    /// Gravity in the URDF's root frame, m/s² (default 0,0,-9.81: −z, ROS REP-103).
    #[arg(
        long,
        value_name = "X,Y,Z",
        value_delimiter = ',',
        allow_negative_numbers = true,
        requires = "from_urdf"
    )]
    gravity: Option<Vec<f64>>,
    /// The scenario whose camera, amplifier, gains and task the imported arm gets (default:
    /// the reference scenario).
    #[arg(long, value_name = "FILE", requires = "from_urdf")]
    base: Option<PathBuf>,
    /// Write the scenario here (atomically) instead of printing it.
    #[arg(long, value_name = "FILE", requires = "from_urdf")]
    out: Option<PathBuf>,
    /// Print the imported parameters and the joint mapping q = q_sign ⊙ q_urdf + q_offset as
    /// JSON (the scenario then goes only to --out).
    #[arg(long, requires = "from_urdf")]
    json: bool,
}

/// Parses `--lock J=V` values, every bad one named in `bad`.
fn locks(raw: &[String], bad: &mut Vec<String>) -> Vec<(String, f64)> {
    let mut out = Vec::new();
    for r in raw {
        match r.split_once('=') {
            Some((j, v)) if !j.is_empty() => match v.trim().parse::<f64>() {
                Ok(x) if x.is_finite() => out.push((j.trim().to_string(), x)),
                _ => bad.push(format!("--lock {r}: the value is not a finite number")),
            },
            _ => bad.push(format!("--lock {r}: expected JOINT=VALUE")),
        }
    }
    out
}

pub fn scenario(args: &ScenarioArgs) -> Result<(), Failure> {
    let Some(urdf_path) = &args.from_urdf else {
        return crate::out(scenario::DEFAULT_SCENARIO_TOML);
    };
    // Every bad option at once.
    let mut bad = Vec::new();
    if args.joints.len() != 2 {
        bad.push("--from-urdf needs --joints J1,J2 (two joint names)".to_string());
    }
    if args.gravity.as_ref().is_some_and(|g| g.len() != 3) {
        bad.push("--gravity: expected X,Y,Z (three numbers, m/s²)".to_string());
    }
    let locks = locks(&args.lock, &mut bad);
    if !bad.is_empty() {
        return Err(Failure::input(bad.join("\n")));
    }
    let (j1, j2) = (&args.joints[0], &args.joints[1]);
    let opts = urdf_arm::Options {
        joints: [j1.clone(), j2.clone()],
        tip: args.tip.clone(),
        locks,
        gravity: args.gravity.as_ref().map(|g| [g[0], g[1], g[2]]),
    };
    let base = match &args.base {
        Some(p) => {
            scenario::Scenario::load_file(p, &[])
                .map_err(Failure::input)?
                .0
        }
        None => scenario::ScenarioFile::default(),
    };
    let text = urdf_arm::read(urdf_path).map_err(Failure::input)?;
    let mut command = format!(
        "amca scenario --from-urdf {} --joints {j1},{j2}",
        urdf_path.display()
    );
    if let Some(t) = &args.tip {
        command += &format!(" --tip {t}");
    }
    for l in &args.lock {
        command += &format!(" --lock {l}");
    }
    if let Some(g) = &args.gravity {
        command += &format!(" --gravity {},{},{}", g[0], g[1], g[2]);
    }
    if let Some(b) = &args.base {
        command += &format!(" --base {}", b.display());
    }
    let imported = urdf_arm::import_scenario(&text, &opts, &base, &command)
        .map_err(|e| Failure::input(format!("{}: {e}", urdf_path.display())))?;
    // What `amca check` would refuse is refused here.
    let built = scenario::Scenario::from_toml(&imported.text).map_err(|e| {
        Failure::input(format!(
            "{}: the imported arm makes no valid scenario: {e}",
            urdf_path.display()
        ))
    })?;
    built.dry_run().map_err(|e| {
        Failure::input(format!(
            "{}: the imported scenario's first control step fails: {e}",
            urdf_path.display()
        ))
    })?;
    for n in &imported.notes {
        eprintln!("note: {n}");
    }
    if args.json {
        crate::out(&format!("{:#}\n", imported.to_json()))?;
    }
    match &args.out {
        None if !args.json => crate::out(&imported.text)?,
        None => {}
        Some(path) => {
            records::write_atomic(path, imported.text.as_bytes())
                .map_err(|e| Failure::output(format!("{}: {e}", path.display())))?;
            eprintln!(
                "wrote {} ({} arm, reach {:.4} m)",
                path.display(),
                imported.arm.model,
                imported.arm.params.l1 + imported.arm.params.l2
            );
        }
    }
    Ok(())
}
