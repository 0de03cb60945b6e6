//! The scenario an imported arm makes: the base scenario with `[robot]`, `controller.model`,
//! the joint limits and the Coulomb friction from the URDF, and the camera moved so that the
//! arm looks in the image as the base's arm does.

use crate::{Options, UrdfArm, UrdfError, import};
use nalgebra::Vector2;
use scenario::task_path::PathKind;
use scenario::{ArmModelKind, Mode, RobotSection, ScenarioFile};

/// Largest h λ the plant's RK4 step is given (it is stable for h λ < 2.785 on a decaying
/// mode e^{−λt}).
const RK4_MARGIN: f64 = 2.5;

/// The base's quintic move carried over in joint space: the base arm's q at its target
/// (`tuning::inverse_kinematics` on the elbow branch of q0), seen through the imported
/// arm's kinematics (2) and camera (3). A
/// similar arm gets the base's pixels back; any other still reaches its target.
fn carry_task(base: &ScenarioFile, file: &mut ScenarioFile, notes: &mut Vec<String>) {
    if base.task.path != PathKind::Quintic {
        return;
    }
    let (Ok(b), Ok(camera)) = (
        scenario::Scenario::build(base),
        file.camera.params.validate(),
    ) else {
        return;
    };
    let x = b.camera().unproject(&b.target());
    let q0 = base.task.q0;
    let Ok(q_f) = tuning::inverse_kinematics(&b.geometry(), &x, q0[1].sin(), q0[0]) else {
        return;
    };
    let (q1, q2) = (q_f[0], q_f[1]);
    let arm = file.robot.params.geometry();
    let y_f = camera.project(&arm.forward_kinematics(&q_f));
    file.task.target = Some([y_f[0], y_f[1]]);
    file.task.target_offset = None;
    notes.push(format!(
        "task: the base's move in joint space, q0 = [{:.4}, {:.4}] → [{q1:.4}, {q2:.4}] rad, target [{:.3}, {:.3}] px",
        base.task.q0[0], base.task.q0[1], y_f[0], y_f[1]
    ));
}

/// The fastest decay rate λ of the free arm's damped motion, max over q2 of the largest
/// eigenvalue of H(q)⁻¹ D, 1/s.
fn fastest_decay(arm: &UrdfArm) -> f64 {
    let theta = arm.params.general_parameters();
    let d = robot_model::general_friction_matrix(&theta);
    (0..64)
        .map(|k| {
            let q = Vector2::new(0.0, k as f64 * std::f64::consts::TAU / 64.0);
            let m = robot_model::general_mass_matrix(&theta, &q)
                .try_inverse()
                .map_or(nalgebra::Matrix2::zeros(), |h| h * d);
            let (tr, det) = (m.trace(), m.determinant());
            (tr + (tr * tr - 4.0 * det).max(0.0).sqrt()) / 2.0
        })
        .fold(0.0, f64::max)
}

/// An imported arm and the scenario written for it.
#[derive(Debug, Clone)]
pub struct Imported {
    /// The arm.
    pub arm: UrdfArm,
    /// The scenario.
    pub file: ScenarioFile,
    /// The scale of the camera's geometry: the arm's reach over the base arm's.
    pub scale: f64,
    /// What the import decided (the arm's notes and the scenario's).
    pub notes: Vec<String>,
    /// The scenario file's text, with a comment naming the source.
    pub text: String,
}

/// Imports the arm of `urdf` (the text of the file `source`, named in the comment) into the
/// scenario `base`. `command` is the command line to name in the comment.
///
/// The scenario keeps the base's camera, amplifier, gains and task, with two changes that
/// keep the task's pixels meaningful: the camera's optical centre O_C and its distance
/// λ + Z (so α_λ = αλ/(λ+Z)), and the target disc's radius, are scaled by
/// s = (l1 + l2) / (l1 + l2 of the base's arm). The arm in the image is then the base's,
/// scaled: q0, every pixel target and path of the task mean the same motion.
pub fn import_scenario(
    urdf: &str,
    opts: &Options,
    base: &ScenarioFile,
    command: &str,
) -> Result<Imported, UrdfError> {
    let arm = import(urdf, opts)?;
    let mut notes = arm.notes.clone();
    let mut file = base.clone();
    let base_reach = base.robot.params.l1 + base.robot.params.l2;
    let reach = arm.params.l1 + arm.params.l2;
    let scale = reach / base_reach;
    let cam = &mut file.camera.params;
    let distance = (cam.lambda + cam.z) * scale;
    if distance - cam.lambda <= 0.0 {
        return Err(UrdfError::Invalid(vec![format!(
            "the arm's reach ({reach} m) is too small for the base scenario's camera (focal length λ = {} m): give a --base scenario with a camera for it",
            cam.lambda
        )]));
    }
    cam.z = distance - cam.lambda;
    cam.optical_center = [cam.optical_center[0] * scale, cam.optical_center[1] * scale];
    file.target.radius *= scale;
    file.robot = RobotSection {
        params: arm.params,
        payload: base.robot.payload,
        theta: None,
    };
    if base.robot.payload > 0.0 {
        notes.push(format!(
            "robot.payload = {} kg comes from the base scenario",
            base.robot.payload
        ));
    }
    carry_task(base, &mut file, &mut notes);
    let lambda = fastest_decay(&arm);
    let h = file.rates.control_period / f64::from(file.rates.plant_substeps.max(1));
    if h * lambda > RK4_MARGIN {
        return Err(UrdfError::Invalid(vec![format!(
            "the joints' damping d = [{}, {}] N·m·s/rad on so little inertia makes the arm settle in 1/λ = {:.3e} s, faster than the plant's RK4 step h = {h:.3e} s (control_period / plant_substeps) integrates (it needs h λ < {RK4_MARGIN}): give a --base scenario with rates.plant_substeps ≥ {}, or a smaller <dynamics damping>",
            arm.params.d1,
            arm.params.d2,
            1.0 / lambda,
            (file.rates.control_period * lambda / RK4_MARGIN).ceil()
        )]));
    }
    file.controller.model = if arm.model == "two-link-general" {
        ArmModelKind::TwoLinkGeneral
    } else {
        ArmModelKind::TwoLink
    };
    if file.controller.model == ArmModelKind::TwoLinkGeneral
        && file.controller.mode == Mode::Voltage
    {
        file.controller.mode = Mode::Torque;
        notes.push("controller.mode: torque (two-link-general has no voltage form)".into());
    }
    if !file.task.theta_hat0.is_empty() {
        file.task.theta_hat0.clear();
        notes.push("task.theta_hat0: emptied (the base's was for another arm)".into());
    }
    for (k, [lo, hi]) in arm.q_limits.iter().enumerate() {
        if let Some(lo) = *lo {
            file.runtime.q_min[k] = lo;
        }
        if let Some(hi) = *hi {
            file.runtime.q_max[k] = hi;
        }
        let (lo, hi) = (file.runtime.q_min[k], file.runtime.q_max[k]);
        let q0 = file.task.q0[k];
        if q0 < lo || q0 > hi {
            notes.push(format!(
                "task.q0[{k}] = {q0} rad is outside joint {}'s limits [{lo:.4}, {hi:.4}] rad (model q): set task.q0",
                k + 1
            ));
        }
    }
    if let Some(v) = arm
        .velocity_limits
        .iter()
        .flatten()
        .copied()
        .reduce(f64::min)
    {
        file.runtime.stop_joint_speed = v;
    }
    file.disturbance.coulomb = arm.coulomb;
    if arm.coulomb.iter().any(|&f| f > 0.0) {
        notes.push(format!(
            "<dynamics friction> [{}, {}] N·m is the true plant's Coulomb friction (disturbance.coulomb), which the {} law does not model",
            arm.coulomb[0], arm.coulomb[1], arm.model
        ));
    }
    let k_a = file.amplifier.k_a;
    let v_max = file.amplifier.v_max;
    for (k, effort) in arm.effort_limits.iter().enumerate() {
        if let Some(e) = *effort {
            let most = k_a[k] * v_max;
            if e < most {
                notes.push(format!(
                    "joint {}'s <limit effort=\"{e}\"> N·m is below what the base's amplifier can give (k_a V_max = {most} N·m): the amplifier is the base's",
                    k + 1
                ));
            }
        }
    }
    let text = format!(
        "# Imported from URDF robot '{}' by `{command}` (docs/urdf.md):\n#   joints {} → {}, tip {} ({}); q = q_sign ⊙ q_urdf + q_offset, q_sign = [{}, {}], q_offset = [{}, {}] rad\n#   camera and target disc scaled by {:.6} from the base scenario (the arm's reach over the base's)\n{}\n{}",
        arm.robot,
        arm.joints[0],
        arm.joints[1],
        arm.tip,
        arm.tip_point,
        arm.q_sign[0],
        arm.q_sign[1],
        arm.q_offset[0],
        arm.q_offset[1],
        scale,
        notes
            .iter()
            .map(|n| format!("#   note: {n}\n"))
            .collect::<String>(),
        scenario::resolved::to_commented_toml(&file)
    );
    Ok(Imported {
        arm,
        file,
        scale,
        notes,
        text,
    })
}

impl Imported {
    /// What `amca scenario --from-urdf --json` prints: `robot`, `joints`, `tip`,
    /// `tip_point`, `model`, `params` (the `[robot]` keys), `q_sign`, `q_offset`
    /// (q = q_sign ⊙ q_urdf + q_offset), `q_limits`, `velocity_limits`, `effort_limits`,
    /// `coulomb`, `bodies`, `axis_tilt`, `gravity_tilt`, `camera_scale`, `notes`.
    pub fn to_json(&self) -> serde_json::Value {
        let a = &self.arm;
        let p = &a.params;
        serde_json::json!({
            "robot": a.robot,
            "joints": a.joints,
            "tip": a.tip,
            "tip_point": a.tip_point,
            "model": a.model,
            "params": {
                "l1": p.l1, "l2": p.l2, "lc1": p.lc1, "lc2": p.lc2, "b1": p.b1, "b2": p.b2,
                "m1": p.m1, "m2": p.m2, "i1": p.i1, "i2": p.i2, "jm1": p.jm1, "jm2": p.jm2,
                "d1": p.d1, "d2": p.d2, "g0": p.g0,
            },
            "q_sign": a.q_sign,
            "q_offset": a.q_offset,
            "q_limits": a.q_limits,
            "velocity_limits": a.velocity_limits,
            "effort_limits": a.effort_limits,
            "coulomb": a.coulomb,
            "bodies": a.bodies,
            "axis_tilt": a.axis_tilt,
            "gravity_tilt": a.gravity_tilt,
            "camera_scale": self.scale,
            "notes": self.notes,
        })
    }
}
