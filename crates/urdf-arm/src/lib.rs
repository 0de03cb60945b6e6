//! A two-joint planar arm from a URDF (`amca scenario --from-urdf`, docs/urdf.md).
//!
//! [`import`] reads the chain root → … → J1 → … → J2 → … → tip of a URDF, locks every
//! joint but J1 and J2 (at 0, at the value given, or — a mimic of a locked joint — at
//! multiplier × its value + offset; a mimic of J1 or J2 is refused), and turns what moves
//! into the planar arm of spec 1.1 / 7:
//!
//! - both joints must be revolute (or continuous) with axes parallel within
//!   [`AXIS_TOLERANCE`] (anti-parallel flips q2's sign), and gravity (default −z of the
//!   URDF's root frame, ROS REP-103, 9.81 m/s²) must lie in the plane of motion within the
//!   same angle;
//! - everything that moves with J1 but not J2 is folded into link 1, everything that moves
//!   with J2 into link 2: masses added, centres of mass averaged, inertia tensors moved to
//!   the common centre of mass (parallel axes) and projected onto the joint axis;
//! - the model's frame has its origin on J1's axis, z along J1's axis, y against gravity;
//!   link 1 runs from J1's axis to J2's, link 2 from J2's axis to the tip (the tip link's
//!   origin, or its centre of mass when that origin lies on J2's axis, as in pendulum URDFs);
//!   each centre of mass is split into its along-link (`lc_i`, negative behind the joint)
//!   and across-link (`b_i`) offsets;
//! - the joint angles map as `q = q_sign ⊙ q_urdf + q_offset`.
//!
//! `<dynamics damping>` becomes viscous friction d_i, `<dynamics friction>` the true
//! plant's Coulomb friction (`disturbance.coulomb`, which no model learns), `<limit>` the
//! runner's joint limits (`runtime.q_min`, `q_max`) and safety stop speed
//! (`runtime.stop_joint_speed`); a zero range is ignored and said. URDFs have no rotor
//! inertia: jm1 = jm2 = 0 (as Pinocchio's armature).
//!
//! ```
//! let urdf = r#"<robot name="r">
//!   <link name="base"/>
//!   <link name="a"><inertial><origin xyz="0.1 0 0"/><mass value="2"/>
//!     <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0.01"/></inertial></link>
//!   <link name="b"><inertial><origin xyz="0.1 0 0"/><mass value="1"/>
//!     <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0.005"/></inertial></link>
//!   <link name="tip"/>
//!   <joint name="j1" type="revolute"><parent link="base"/><child link="a"/>
//!     <origin rpy="1.5707963267948966 0 0"/><axis xyz="0 0 1"/></joint>
//!   <joint name="j2" type="revolute"><parent link="a"/><child link="b"/>
//!     <origin xyz="0.3 0 0"/><axis xyz="0 0 1"/></joint>
//!   <joint name="t" type="fixed"><parent link="b"/><child link="tip"/>
//!     <origin xyz="0.25 0 0"/></joint>
//! </robot>"#;
//! let arm = urdf_arm::import(urdf, &urdf_arm::Options::new("j1", "j2")).unwrap();
//! assert!((arm.params.l1 - 0.3).abs() < 1e-12 && (arm.params.l2 - 0.25).abs() < 1e-12);
//! assert!((arm.params.lc1 - 0.1).abs() < 1e-12 && arm.params.b1.abs() < 1e-12);
//! assert_eq!(arm.model, "two-link");
//! ```

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector2, Vector3};
use robot_model::PhysicalParams;
use std::collections::HashMap;

mod scenario_out;
mod xml;
pub use scenario_out::{Imported, import_scenario};

/// Largest angle between the two joint axes, and between gravity and the plane of motion,
/// rad. Real URDFs write rotations with rounded digits (rpy = 1.5708 is π/2 + 3.7e-6), so
/// the axes they mean to be parallel are off by ~1e-6; the planar model then misses terms of
/// that relative size.
pub const AXIS_TOLERANCE: f64 = 1e-4;

/// Across-link offsets |b_i| at or below this fraction of the reach l1 + l2 are taken as
/// zero, and the arm written for `two-link` (H and g then stay within ~1e-9 of the general
/// model's); larger ones make it `two-link-general`.
pub const OFFSET_TOLERANCE: f64 = 1e-9;

/// Shortest link, m: J2's axis this close to J1's (or the tip this close to J2's axis)
/// leaves no link.
pub const MIN_LINK_LENGTH: f64 = 1e-6;

/// Largest URDF file read, bytes (checked before it is held).
pub const MAX_URDF_BYTES: u64 = 64 << 20;

/// Deepest nesting of XML elements read (a URDF nests 4 deep; the parser recurses).
pub const MAX_XML_DEPTH: usize = 64;

/// Gravity of REP-103: −z of the root frame, m/s².
pub const DEFAULT_GRAVITY: [f64; 3] = [0.0, 0.0, -9.81];

/// What to import.
#[derive(Debug, Clone, PartialEq)]
pub struct Options {
    /// J1 (the shoulder) and J2 (the elbow), by name.
    pub joints: [String; 2],
    /// The link whose origin the camera sees (default: the one end of the chain after J2).
    pub tip: Option<String>,
    /// Locked joints' values (rad or m); every other joint is locked at 0.
    pub locks: Vec<(String, f64)>,
    /// Gravity in the root frame, m/s² (default [`DEFAULT_GRAVITY`]).
    pub gravity: Option<[f64; 3]>,
}

impl Options {
    /// J1 and J2, every default.
    pub fn new(j1: &str, j2: &str) -> Options {
        Options {
            joints: [j1.to_string(), j2.to_string()],
            tip: None,
            locks: Vec::new(),
            gravity: None,
        }
    }
}

/// Why no arm was imported.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum UrdfError {
    /// The file could not be read (or is too large).
    #[error("{0}")]
    Read(String),
    /// It is not a URDF.
    #[error("not a URDF: {0}")]
    Parse(String),
    /// It is a URDF, but not one a two-link arm can be made of: every problem, one per line.
    #[error("{}", .0.join("\n"))]
    Invalid(Vec<String>),
}

/// One link folded into a rigid body: mass, centre of mass and inertia about it (root frame).
#[derive(Debug, Clone, Copy)]
struct Body {
    mass: f64,
    com: Vector3<f64>,
    inertia: Matrix3<f64>,
}

impl Body {
    fn empty() -> Body {
        Body {
            mass: 0.0,
            com: Vector3::zeros(),
            inertia: Matrix3::zeros(),
        }
    }

    /// The two bodies as one (parallel-axis theorem about the common centre of mass).
    fn add(&self, o: &Body) -> Body {
        let mass = self.mass + o.mass;
        if mass <= 0.0 {
            return Body::empty();
        }
        let com = (self.com * self.mass + o.com * o.mass) / mass;
        let shift = |b: &Body| {
            let d = b.com - com;
            (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * b.mass
        };
        Body {
            mass,
            com,
            inertia: self.inertia + shift(self) + o.inertia + shift(o),
        }
    }
}

/// The arm a URDF's two joints make (see the crate docs).
#[derive(Debug, Clone, PartialEq)]
pub struct UrdfArm {
    /// The URDF's robot name.
    pub robot: String,
    /// J1, J2.
    pub joints: [String; 2],
    /// The tip link.
    pub tip: String,
    /// Where the tip point is: the tip link's "origin" or its "centre of mass".
    pub tip_point: &'static str,
    /// The links folded into link 1 and link 2.
    pub bodies: [Vec<String>; 2],
    /// The arm (jm1 = jm2 = 0; g0 the gravity in the plane).
    pub params: PhysicalParams,
    /// `two-link` or `two-link-general` (offsets above [`OFFSET_TOLERANCE`]).
    pub model: &'static str,
    /// q = q_sign ⊙ q_urdf + q_offset.
    pub q_sign: [f64; 2],
    /// q = q_sign ⊙ q_urdf + q_offset, rad.
    pub q_offset: [f64; 2],
    /// Joint limits [lower, upper] in the model's q, rad (None: none, infinite, or a zero
    /// range).
    pub q_limits: [[Option<f64>; 2]; 2],
    /// `<limit velocity>`, rad/s (None: none or 0).
    pub velocity_limits: [Option<f64>; 2],
    /// `<limit effort>`, N·m (None: none or 0).
    pub effort_limits: [Option<f64>; 2],
    /// `<dynamics friction>`, N·m.
    pub coulomb: [f64; 2],
    /// Angle between the two axes, rad.
    pub axis_tilt: f64,
    /// Angle between gravity and the plane of motion, rad (0 without gravity).
    pub gravity_tilt: f64,
    /// What the import decided that the user should know.
    pub notes: Vec<String>,
}

/// Reads the URDF at `path`, at most [`MAX_URDF_BYTES`] (checked before it is held).
pub fn read(path: &std::path::Path) -> Result<String, UrdfError> {
    use std::io::Read;
    let file = std::fs::File::open(path)
        .map_err(|e| UrdfError::Read(format!("{}: {e}", path.display())))?;
    let mut text = String::new();
    file.take(MAX_URDF_BYTES + 1)
        .read_to_string(&mut text)
        .map_err(|e| UrdfError::Read(format!("{}: {e}", path.display())))?;
    if text.len() as u64 > MAX_URDF_BYTES {
        return Err(UrdfError::Read(format!(
            "{}: more than {MAX_URDF_BYTES} bytes (64 MiB): not a URDF this tool reads",
            path.display()
        )));
    }
    Ok(text)
}

fn pose(p: &urdf_rs::Pose) -> Isometry3<f64> {
    let [x, y, z] = p.xyz.0;
    let [r, pi, ya] = p.rpy.0;
    // URDF's rpy: R = Rz(yaw) Ry(pitch) Rx(roll), which is nalgebra's from_euler_angles.
    Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_euler_angles(r, pi, ya),
    )
}

/// The first eight of `names`, quoted, for a message: `'a', 'b'`.
fn listed<'a>(names: impl IntoIterator<Item = &'a str>) -> String {
    names
        .into_iter()
        .take(8)
        .map(|n| format!("'{n}'"))
        .collect::<Vec<_>>()
        .join(", ")
}

fn finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

fn is_revolute(t: &urdf_rs::JointType) -> bool {
    matches!(
        t,
        urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous
    )
}

fn type_name(t: &urdf_rs::JointType) -> &'static str {
    use urdf_rs::JointType as T;
    match t {
        T::Revolute => "revolute",
        T::Continuous => "continuous",
        T::Prismatic => "prismatic",
        T::Fixed => "fixed",
        T::Floating => "floating",
        T::Planar => "planar",
        T::Spherical => "spherical",
    }
}

/// The joint's motion at `value` (identity for joints without one coordinate).
fn motion(j: &urdf_rs::Joint, axis: &Vector3<f64>, value: f64) -> Isometry3<f64> {
    use urdf_rs::JointType as T;
    match j.joint_type {
        T::Revolute | T::Continuous => Isometry3::from_parts(
            Translation3::identity(),
            UnitQuaternion::from_scaled_axis(axis * value),
        ),
        T::Prismatic => {
            Isometry3::from_parts(Translation3::from(axis * value), UnitQuaternion::identity())
        }
        _ => Isometry3::identity(),
    }
}

/// Imports the arm J1–J2–tip of the URDF `text` (see the crate docs). Every problem found is
/// reported at once.
pub fn import(text: &str, opts: &Options) -> Result<UrdfArm, UrdfError> {
    if xml::depth(text, MAX_XML_DEPTH) > MAX_XML_DEPTH {
        return Err(UrdfError::Parse(format!(
            "its elements nest deeper than {MAX_XML_DEPTH}"
        )));
    }
    // Visuals, collisions and materials (meshes, textures) are not read: dropped before
    // parsing, so that what urdf-rs is stricter about than urdfdom does not refuse an arm.
    let text = xml::strip(text, &["visual", "collision", "material"]);
    let robot = urdf_rs::read_from_string(&text).map_err(|e| UrdfError::Parse(e.to_string()))?;
    let mut problems = Vec::new();
    let mut notes = Vec::new();

    // Names are unique (urdfdom refuses a repeated one; a map would keep the last).
    for (what, names) in [
        (
            "link",
            robot
                .links
                .iter()
                .map(|l| l.name.as_str())
                .collect::<Vec<_>>(),
        ),
        (
            "joint",
            robot.joints.iter().map(|j| j.name.as_str()).collect(),
        ),
    ] {
        let mut seen = std::collections::HashSet::new();
        let mut repeated: Vec<&str> = names.into_iter().filter(|n| !seen.insert(*n)).collect();
        repeated.sort_unstable();
        repeated.dedup();
        for n in repeated.iter().take(8) {
            problems.push(format!("the URDF has more than one {what} named '{n}'"));
        }
    }
    if !problems.is_empty() {
        return Err(UrdfError::Invalid(problems));
    }

    // The tree: each link's parent joint, one root.
    let link_index: HashMap<&str, usize> = robot
        .links
        .iter()
        .enumerate()
        .map(|(i, l)| (l.name.as_str(), i))
        .collect();
    let joint_index: HashMap<&str, usize> = robot
        .joints
        .iter()
        .enumerate()
        .map(|(i, j)| (j.name.as_str(), i))
        .collect();
    let mut parent_joint: Vec<Option<usize>> = vec![None; robot.links.len()];
    let mut children: Vec<Vec<usize>> = vec![Vec::new(); robot.links.len()];
    for (ji, j) in robot.joints.iter().enumerate() {
        let (p, c) = (
            link_index.get(j.parent.link.as_str()),
            link_index.get(j.child.link.as_str()),
        );
        for (role, name, found) in [("parent", &j.parent.link, p), ("child", &j.child.link, c)] {
            if found.is_none() {
                problems.push(format!(
                    "joint '{}': its {role} '{name}' is not a link of the URDF",
                    j.name
                ));
            }
        }
        let (Some(&p), Some(&c)) = (p, c) else {
            continue;
        };
        if let Some(other) = parent_joint[c] {
            problems.push(format!(
                "link '{}' is the child of two joints ('{}' and '{}'): a URDF is a tree",
                j.child.link, robot.joints[other].name, j.name
            ));
            continue;
        }
        parent_joint[c] = Some(ji);
        children[p].push(ji);
    }
    let roots: Vec<usize> = (0..robot.links.len())
        .filter(|&l| parent_joint[l].is_none())
        .collect();
    if roots.len() != 1 {
        problems.push(format!(
            "the URDF has {} root links ({}): it needs exactly one",
            roots.len(),
            listed(roots.iter().map(|&l| robot.links[l].name.as_str()))
        ));
    }
    if !problems.is_empty() {
        return Err(UrdfError::Invalid(problems));
    }
    let root = roots[0];

    // The two joints.
    let mut jid = [0usize; 2];
    for (k, name) in opts.joints.iter().enumerate() {
        match joint_index.get(name.as_str()) {
            None => {
                let movable: Vec<&str> = robot
                    .joints
                    .iter()
                    .filter(|j| is_revolute(&j.joint_type))
                    .take(24)
                    .map(|j| j.name.as_str())
                    .collect();
                problems.push(if movable.is_empty() {
                    format!("--joints: the URDF has no joint '{name}' (nor any revolute joint)")
                } else {
                    format!(
                        "--joints: the URDF has no joint '{name}' (its revolute joints: {})",
                        movable.join(", ")
                    )
                })
            }
            Some(&i) => {
                jid[k] = i;
                let j = &robot.joints[i];
                if !is_revolute(&j.joint_type) {
                    problems.push(format!(
                        "joint '{name}' is {}: the two-link arm's joints must be revolute (or continuous)",
                        type_name(&j.joint_type)
                    ));
                }
                let (d, f) = j
                    .dynamics
                    .as_ref()
                    .map_or((0.0, 0.0), |d| (d.damping, d.friction));
                if !(d.is_finite() && d >= 0.0 && f.is_finite() && f >= 0.0) {
                    problems.push(format!(
                        "joint '{name}': <dynamics damping=\"{d}\" friction=\"{f}\"> must be finite and ≥ 0"
                    ));
                }
            }
        }
    }
    if opts.joints[0] == opts.joints[1] {
        problems.push(format!(
            "--joints names '{}' twice: give two different joints",
            opts.joints[0]
        ));
    }
    // Locks.
    let mut lock_value: HashMap<usize, f64> = HashMap::new();
    let mut seen_locks = std::collections::HashSet::new();
    for (name, v) in &opts.locks {
        match joint_index.get(name.as_str()) {
            None => problems.push(format!("--lock {name}: the URDF has no joint '{name}'")),
            Some(&i) => {
                let j = &robot.joints[i];
                if !seen_locks.insert(i) {
                    problems.push(format!("--lock {name} is given twice"));
                } else if let Some(m) = &j.mimic {
                    problems.push(format!(
                        "--lock {name}: joint '{name}' mimics '{}': lock that one instead",
                        m.joint
                    ));
                } else if opts.joints.contains(name) {
                    problems.push(format!(
                        "--lock {name}: '{name}' is one of --joints, which move"
                    ));
                } else if !v.is_finite() {
                    problems.push(format!("--lock {name}={v}: not a finite number"));
                } else if !matches!(
                    j.joint_type,
                    urdf_rs::JointType::Revolute
                        | urdf_rs::JointType::Continuous
                        | urdf_rs::JointType::Prismatic
                ) {
                    problems.push(format!(
                        "--lock {name}: joint '{name}' is {}, which has no single value to lock at",
                        type_name(&j.joint_type)
                    ));
                } else {
                    let l = &j.limit;
                    if j.joint_type != urdf_rs::JointType::Continuous
                        && l.upper > l.lower
                        && (*v < l.lower || *v > l.upper)
                    {
                        notes.push(format!(
                            "--lock {name}={v} is outside the joint's limits [{}, {}]",
                            l.lower, l.upper
                        ));
                    }
                    lock_value.insert(i, *v);
                }
            }
        }
    }
    // Mimic joints: one that follows J1 or J2 moves with it, which no two-link arm models;
    // one that follows a locked joint sits at multiplier × its value + offset.
    let mut mimic_value: HashMap<usize, f64> = HashMap::new();
    for (i, j) in robot.joints.iter().enumerate() {
        let Some(m) = &j.mimic else { continue };
        match joint_index.get(m.joint.as_str()) {
            None => problems.push(format!(
                "joint '{}' mimics '{}', which is not a joint of the URDF",
                j.name, m.joint
            )),
            Some(&d) if opts.joints.contains(&m.joint) => problems.push(format!(
                "joint '{}' mimics '{}', so it moves with it: the two-link arm cannot follow a second joint that moves (remove the <mimic> to lock it)",
                j.name, robot.joints[d].name
            )),
            Some(&d) => {
                let v = m.multiplier.unwrap_or(1.0) * lock_value.get(&d).copied().unwrap_or(0.0)
                    + m.offset.unwrap_or(0.0);
                if v != 0.0 {
                    notes.push(format!(
                        "joint '{}' mimics '{}': locked at {v}",
                        j.name, m.joint
                    ));
                }
                mimic_value.insert(i, v);
            }
        }
    }
    let gravity = Vector3::from(opts.gravity.unwrap_or(DEFAULT_GRAVITY));
    if !finite(gravity.as_slice()) {
        problems.push("--gravity: not three finite numbers".to_string());
    }
    if !problems.is_empty() {
        return Err(UrdfError::Invalid(problems));
    }

    // Every joint's axis and every link's pose, at q_urdf = 0 with the locks.
    let mut axis: Vec<Vector3<f64>> = vec![Vector3::x(); robot.joints.len()];
    for (i, j) in robot.joints.iter().enumerate() {
        let a = Vector3::from(j.axis.xyz.0);
        let moves = is_revolute(&j.joint_type) || j.joint_type == urdf_rs::JointType::Prismatic;
        if !finite(&j.origin.xyz.0) || !finite(&j.origin.rpy.0) {
            problems.push(format!(
                "joint '{}': <origin> is not finite numbers",
                j.name
            ));
        }
        if moves && (!finite(a.as_slice()) || a.norm() < 1e-12) {
            problems.push(format!(
                "joint '{}': <axis xyz=\"{} {} {}\"> is not a direction",
                j.name, a[0], a[1], a[2]
            ));
        } else if moves {
            axis[i] = a.normalize();
        }
    }
    if !problems.is_empty() {
        return Err(UrdfError::Invalid(problems));
    }
    let mut link_pose: Vec<Option<Isometry3<f64>>> = vec![None; robot.links.len()];
    // The joint frame (after <origin>, before the motion) of every joint.
    let mut joint_frame: Vec<Isometry3<f64>> = vec![Isometry3::identity(); robot.joints.len()];
    link_pose[root] = Some(Isometry3::identity());
    let mut stack = vec![root];
    while let Some(l) = stack.pop() {
        let Some(t) = link_pose[l] else { continue };
        for &ji in &children[l] {
            let j = &robot.joints[ji];
            let c = link_index[j.child.link.as_str()];
            let frame = t * pose(&j.origin);
            joint_frame[ji] = frame;
            let value = if ji == jid[0] || ji == jid[1] {
                0.0
            } else {
                lock_value
                    .get(&ji)
                    .or(mimic_value.get(&ji))
                    .copied()
                    .unwrap_or(0.0)
            };
            link_pose[c] = Some(frame * motion(j, &axis[ji], value));
            stack.push(c);
        }
    }
    let unreached: Vec<&str> = (0..robot.links.len())
        .filter(|&l| link_pose[l].is_none())
        .map(|l| robot.links[l].name.as_str())
        .collect();
    if !unreached.is_empty() {
        return Err(UrdfError::Invalid(vec![format!(
            "links {} do not hang from the root '{}': their joints make a cycle (a URDF is a tree)",
            listed(unreached.iter().copied()),
            robot.links[root].name
        )]));
    }

    // The chain: J2 below J1, the tip below J2.
    let child_of = |ji: usize| link_index[robot.joints[ji].child.link.as_str()];
    let below = |link: usize, ancestor: usize| {
        let mut l = link;
        loop {
            if l == ancestor {
                return true;
            }
            match parent_joint[l] {
                Some(j) => l = link_index[robot.joints[j].parent.link.as_str()],
                None => return false,
            }
        }
    };
    let (j1, j2) = (&robot.joints[jid[0]], &robot.joints[jid[1]]);
    let (c1, c2) = (child_of(jid[0]), child_of(jid[1]));
    if !below(c2, c1) {
        return Err(UrdfError::Invalid(vec![format!(
            "no chain from joint '{}' to joint '{}': '{}' does not move with '{}' (J2 must lie below J1 in the URDF's tree; swap them?)",
            j1.name, j2.name, j2.name, j1.name
        )]));
    }
    // The subtree of a link.
    let subtree = |top: usize| {
        let mut out = Vec::new();
        let mut st = vec![top];
        while let Some(l) = st.pop() {
            out.push(l);
            st.extend(children[l].iter().map(|&ji| child_of(ji)));
        }
        out
    };
    let body2_links = subtree(c2);
    let mut in_body2 = vec![false; robot.links.len()];
    for &l in &body2_links {
        in_body2[l] = true;
    }
    let body1_links: Vec<usize> = subtree(c1).into_iter().filter(|&l| !in_body2[l]).collect();
    let tip = match &opts.tip {
        Some(name) => match link_index.get(name.as_str()) {
            None => {
                return Err(UrdfError::Invalid(vec![format!(
                    "--tip: the URDF has no link '{name}'"
                )]));
            }
            Some(&t) if !in_body2[t] => {
                return Err(UrdfError::Invalid(vec![format!(
                    "--tip {name}: link '{name}' does not move with joint '{}' (the tip must lie below J2)",
                    j2.name
                )]));
            }
            Some(&t) => t,
        },
        None => {
            // The deepest link below J2, if only one is that deep (depths in one pass).
            let mut depth = vec![0usize; robot.links.len()];
            let mut queue = std::collections::VecDeque::from([c2]);
            while let Some(l) = queue.pop_front() {
                for &ji in &children[l] {
                    let c = child_of(ji);
                    depth[c] = depth[l] + 1;
                    queue.push_back(c);
                }
            }
            let deepest = body2_links.iter().map(|&l| depth[l]).max().unwrap_or(0);
            let ends: Vec<usize> = body2_links
                .iter()
                .copied()
                .filter(|&l| depth[l] == deepest)
                .collect();
            if ends.len() > 1 {
                let mut names: Vec<&str> =
                    ends.iter().map(|&l| robot.links[l].name.as_str()).collect();
                names.sort_unstable();
                return Err(UrdfError::Invalid(vec![format!(
                    "the chain after joint '{}' ends in several links ({}): say which one the camera sees with --tip",
                    j2.name,
                    names.join(", ")
                )]));
            }
            ends[0]
        }
    };

    // The plane: z along J1's axis.
    let n = joint_frame[jid[0]].rotation * axis[jid[0]];
    let a2 = joint_frame[jid[1]].rotation * axis[jid[1]];
    let axis_tilt = n.cross(&a2).norm().min(1.0).asin();
    if axis_tilt > AXIS_TOLERANCE {
        problems.push(format!(
            "the axes of joints '{}' and '{}' are not parallel: {:.3e} rad ({:.4}°) apart at q = 0 (with the locks), above the {AXIS_TOLERANCE:e} rad a planar arm allows",
            j1.name,
            j2.name,
            axis_tilt,
            axis_tilt.to_degrees()
        ));
    }
    let s2 = if n.dot(&a2) < 0.0 { -1.0 } else { 1.0 };
    let g_norm = gravity.norm();
    let (x_m, y_m, g0, gravity_tilt) = if g_norm == 0.0 {
        // No gravity: x along link 1 at q = 0.
        let d = joint_frame[jid[1]].translation.vector - joint_frame[jid[0]].translation.vector;
        let d = d - n * n.dot(&d);
        let x = if d.norm() > 0.0 {
            d.normalize()
        } else {
            n.cross(&Vector3::x())
        };
        (x, n.cross(&x), 0.0, 0.0)
    } else {
        let along = gravity.dot(&n);
        let tilt = (along.abs() / g_norm).min(1.0).asin();
        let in_plane = gravity - n * along;
        if tilt > AXIS_TOLERANCE {
            let what = if in_plane.norm() <= g_norm * AXIS_TOLERANCE {
                "along the joints' axes: it exerts no torque on them, and the plane of motion is horizontal (a two-link arm here needs --gravity 0,0,0, or locks that make the plane vertical)".to_string()
            } else {
                format!(
                    "{:.4}° out of the plane of motion ({:.4} m/s² along the axes): the two-link model's gravity acts in its plane (lock the other joints so that the plane is vertical, or give --gravity in the plane)",
                    tilt.to_degrees(),
                    along.abs()
                )
            };
            problems.push(format!(
                "gravity [{}, {}, {}] m/s² is {what}",
                gravity[0], gravity[1], gravity[2]
            ));
        }
        let y = -in_plane.normalize();
        (y.cross(&n), y, in_plane.norm(), tilt)
    };
    let plane = |v: Vector3<f64>| Vector2::new(v.dot(&x_m), v.dot(&y_m));
    let p1 = joint_frame[jid[0]].translation.vector;
    let p2 = joint_frame[jid[1]].translation.vector;

    // Fold the bodies.
    let mut massless = [Vec::new(), Vec::new()];
    let mut fold = |links: &[usize], k: usize, problems: &mut Vec<String>| {
        let mut body = Body::empty();
        for &l in links {
            let link = &robot.links[l];
            let inertial = &link.inertial;
            let m = inertial.mass.value;
            let i = &inertial.inertia;
            let tensor = Matrix3::new(
                i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz,
            );
            if !m.is_finite() || m < 0.0 || !finite(tensor.as_slice()) {
                problems.push(format!(
                    "link '{}': <inertial> has mass {m} and inertia {:?}: needs a mass ≥ 0 and finite inertia",
                    link.name,
                    [i.ixx, i.ixy, i.ixz, i.iyy, i.iyz, i.izz]
                ));
                continue;
            }
            if !finite(&inertial.origin.xyz.0) || !finite(&inertial.origin.rpy.0) {
                problems.push(format!(
                    "link '{}': <inertial><origin> is not finite numbers",
                    link.name
                ));
                continue;
            }
            if m == 0.0 {
                massless[k].push(link.name.clone());
                continue;
            }
            // A rigid body's inertia tensor is positive semi-definite (its principal moments
            // also obey the triangle inequality; a projection needs only the first).
            let moments = tensor.symmetric_eigenvalues();
            let scale = moments.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            if moments.iter().any(|&v| v < -1e-9 * scale) {
                problems.push(format!(
                    "link '{}': <inertia> has a negative principal moment ({:.4e}, {:.4e}, {:.4e} kg·m²): no rigid body has it",
                    link.name, moments[0], moments[1], moments[2]
                ));
                continue;
            }
            let Some(t) = link_pose[l] else { continue };
            let frame = t * pose(&inertial.origin);
            let r: Rotation3<f64> = frame.rotation.to_rotation_matrix();
            let part = Body {
                mass: m,
                com: frame.translation.vector,
                inertia: r.matrix() * tensor * r.matrix().transpose(),
            };
            body = body.add(&part);
        }
        body
    };
    let b1 = fold(&body1_links, 0, &mut problems);
    let b2 = fold(&body2_links, 1, &mut problems);
    for (k, (body, links)) in [(&b1, &body1_links), (&b2, &body2_links)]
        .into_iter()
        .enumerate()
    {
        if body.mass <= 0.0 {
            problems.push(format!(
                "joint '{}' moves no mass: no link it moves ({}) has an <inertial> with a mass",
                opts.joints[k],
                listed(links.iter().map(|&l| robot.links[l].name.as_str()))
            ));
        }
    }
    if !problems.is_empty() {
        return Err(UrdfError::Invalid(problems));
    }

    // Link 1: J1's axis to J2's; link 2: J2's axis to the tip.
    let d12 = plane(p2 - p1);
    let l1 = d12.norm();
    let tip_origin = link_pose[tip].map_or(p2, |t| t.translation.vector);
    let mut tip_point = "origin";
    let mut d2t = plane(tip_origin - p2);
    let tip_inertial = &robot.links[tip].inertial;
    if d2t.norm() < MIN_LINK_LENGTH && tip_inertial.mass.value > 0.0 {
        // A pendulum's last link: its frame sits on the joint; take its centre of mass.
        let com =
            link_pose[tip].map_or(p2, |t| (t * pose(&tip_inertial.origin)).translation.vector);
        d2t = plane(com - p2);
        tip_point = "centre of mass";
        notes.push(format!(
            "the tip link '{}' has its origin on the axis of joint '{}': the tip point is its centre of mass",
            robot.links[tip].name, j2.name
        ));
    }
    let l2 = d2t.norm();
    if l1 < MIN_LINK_LENGTH {
        problems.push(format!(
            "the axis of joint '{}' passes through that of joint '{}' ({l1:e} m apart in the plane): there is no link 1",
            j2.name, j1.name
        ));
    }
    if l2 < MIN_LINK_LENGTH {
        problems.push(format!(
            "the tip '{}' lies on the axis of joint '{}' ({l2:e} m from it in the plane): give a --tip further down the chain",
            robot.links[tip].name, j2.name
        ));
    }
    if !problems.is_empty() {
        return Err(UrdfError::Invalid(problems));
    }
    let e1 = d12 / l1;
    let e2 = d2t / l2;
    let perp = |e: Vector2<f64>| Vector2::new(-e[1], e[0]);
    let r1 = plane(b1.com - p1);
    let r2 = plane(b2.com - p2);
    let (lc1, off1) = (r1.dot(&e1), r1.dot(&perp(e1)));
    let (lc2, off2) = (r2.dot(&e2), r2.dot(&perp(e2)));
    let angle = |v: Vector2<f64>| v[1].atan2(v[0]);
    let q1_0 = angle(e1);
    let mut q2_0 = angle(e2) - q1_0;
    if q2_0 > std::f64::consts::PI {
        q2_0 -= std::f64::consts::TAU;
    } else if q2_0 <= -std::f64::consts::PI {
        q2_0 += std::f64::consts::TAU;
    }
    let reach = l1 + l2;
    let general = off1.abs() > OFFSET_TOLERANCE * reach || off2.abs() > OFFSET_TOLERANCE * reach;
    let (off1, off2) = if general { (off1, off2) } else { (0.0, 0.0) };
    let inertia_about_axis = |b: &Body| (n.transpose() * b.inertia * n)[(0, 0)];
    let damping = |j: &urdf_rs::Joint| j.dynamics.as_ref().map_or(0.0, |d| d.damping);
    let friction = |j: &urdf_rs::Joint| j.dynamics.as_ref().map_or(0.0, |d| d.friction);
    let params = PhysicalParams {
        l1,
        l2,
        lc1,
        lc2,
        b1: off1,
        b2: off2,
        m1: b1.mass,
        m2: b2.mass,
        i1: inertia_about_axis(&b1),
        i2: inertia_about_axis(&b2),
        jm1: 0.0,
        jm2: 0.0,
        d1: damping(j1),
        d2: damping(j2),
        g0,
    };
    let q_sign = [1.0, s2];
    let q_offset = [q1_0, q2_0];

    // Limits, in the model's q.
    let mut q_limits = [[None, None], [None, None]];
    let mut velocity_limits = [None, None];
    let mut effort_limits = [None, None];
    for (k, j) in [j1, j2].into_iter().enumerate() {
        let l = &j.limit;
        if j.joint_type == urdf_rs::JointType::Continuous {
            notes.push(format!(
                "joint '{}' is continuous: its runtime.q_min/q_max stay the base scenario's (widen them for a joint that turns further)",
                j.name
            ));
        } else if l.upper > l.lower {
            // In the model's q; q_sign = −1 swaps the ends. A URDF 1.2 limit may give one
            // end only (the other infinite): that end is kept.
            let map = |v: f64| v.is_finite().then_some(q_sign[k] * v + q_offset[k]);
            let (lo, hi) = (map(l.lower), map(l.upper));
            q_limits[k] = if q_sign[k] > 0.0 { [lo, hi] } else { [hi, lo] };
        } else {
            notes.push(format!(
                "joint '{}': <limit lower=\"{}\" upper=\"{}\"> is no range; its joint limits stay the base scenario's",
                j.name, l.lower, l.upper
            ));
        }
        if l.velocity > 0.0 && l.velocity.is_finite() {
            velocity_limits[k] = Some(l.velocity);
        } else if j.joint_type == urdf_rs::JointType::Revolute {
            notes.push(format!(
                "joint '{}': <limit velocity=\"{}\"> is ignored",
                j.name, l.velocity
            ));
        }
        if l.effort > 0.0 && l.effort.is_finite() {
            effort_limits[k] = Some(l.effort);
        }
    }
    for (k, names) in massless.iter().enumerate() {
        if !names.is_empty() {
            notes.push(format!(
                "links without mass (no <inertial>, or mass 0) in link {}'s body: {}",
                k + 1,
                names.join(", ")
            ));
        }
    }
    let name = |ls: &[usize]| ls.iter().map(|&l| robot.links[l].name.clone()).collect();
    Ok(UrdfArm {
        robot: robot.name.clone(),
        joints: opts.joints.clone(),
        tip: robot.links[tip].name.clone(),
        tip_point,
        bodies: [name(&body1_links), name(&body2_links)],
        params,
        model: if general {
            "two-link-general"
        } else {
            "two-link"
        },
        q_sign,
        q_offset,
        q_limits,
        velocity_limits,
        effort_limits,
        coulomb: [friction(j1), friction(j2)],
        axis_tilt,
        gravity_tilt,
        notes,
    })
}
