//! The import against arms written out by hand: a URDF made from known physical parameters,
//! placed anywhere in its root frame, gives those parameters back; every malformed chain is
//! refused with what is wrong. (Pinocchio checks real URDFs: tests/python/test_urdf.py.)

use nalgebra::{Rotation3, Vector3};
use robot_model::PhysicalParams;
use urdf_arm::{Options, UrdfError, import};

/// The arm of a URDF that the import must give back.
fn arm() -> PhysicalParams {
    PhysicalParams {
        b1: 0.021,
        b2: -0.034,
        ..PhysicalParams::default()
    }
}

/// How the test URDF is written.
struct Spec {
    /// The mount's rotation (root → base), rpy.
    mount_rpy: [f64; 3],
    mount_xyz: [f64; 3],
    elbow_axis: [f64; 3],
    elbow_rpy: [f64; 3],
    elbow_type: &'static str,
    link2_inertial: bool,
}

impl Default for Spec {
    fn default() -> Self {
        Spec {
            mount_rpy: [0.3, -1.1, 2.0],
            mount_xyz: [0.5, -0.2, 0.8],
            elbow_axis: [0.0, 0.0, 1.0],
            elbow_rpy: [0.0, 0.0, 0.0],
            elbow_type: "revolute",
            link2_inertial: true,
        }
    }
}

fn v3(v: [f64; 3]) -> String {
    format!("{:?} {:?} {:?}", v[0], v[1], v[2])
}

/// A URDF of `arm()`: the base frame has z along both joint axes and y up; link frames have
/// x along the link. Centres of mass sit off the plane (z) too, with products of inertia
/// that do not act about the axis, and the inertial frame turned about z.
fn urdf(s: &Spec) -> String {
    let p = arm();
    let inertial = |x: f64, y: f64, z: f64, m: f64, izz: f64| {
        format!(
            r#"<inertial><origin xyz="{x:?} {y:?} {z:?}" rpy="0 0 0.7"/><mass value="{m:?}"/>
             <inertia ixx="0.02" ixy="0.001" ixz="0.003" iyy="0.03" iyz="-0.002" izz="{izz:?}"/></inertial>"#
        )
    };
    let link2 = if s.link2_inertial {
        inertial(p.lc2, p.b2, -0.01, p.m2, p.i2)
    } else {
        String::new()
    };
    format!(
        r#"<?xml version="1.0"?>
<robot name="test_arm">
  <link name="world"/>
  <link name="base"><inertial><mass value="3"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
  <link name="link1">{}</link>
  <link name="link2">{link2}</link>
  <link name="tool"/>
  <joint name="mount" type="fixed"><parent link="world"/><child link="base"/>
    <origin xyz="{}" rpy="{}"/></joint>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="link1"/>
    <origin xyz="0 0 0.05"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="2" effort="30" velocity="3"/><dynamics damping="{:?}" friction="0.2"/></joint>
  <joint name="elbow" type="{}"><parent link="link1"/><child link="link2"/>
    <origin xyz="{:?} 0 0.03" rpy="{}"/><axis xyz="{}"/>
    <limit lower="0" upper="0" effort="0" velocity="0"/><dynamics damping="{:?}"/></joint>
  <joint name="tool_joint" type="fixed"><parent link="link2"/><child link="tool"/>
    <origin xyz="{:?} 0 0.04"/></joint>
</robot>"#,
        inertial(p.lc1, p.b1, 0.02, p.m1, p.i1),
        v3(s.mount_xyz),
        v3(s.mount_rpy),
        p.d1,
        s.elbow_type,
        p.l1,
        v3(s.elbow_rpy),
        v3(s.elbow_axis),
        p.d2,
        p.l2,
    )
}

/// Gravity pointing along the base frame's −y, written in the root frame.
fn gravity(s: &Spec) -> [f64; 3] {
    let [r, p, y] = s.mount_rpy;
    let g = Rotation3::from_euler_angles(r, p, y) * Vector3::new(0.0, -9.81, 0.0);
    [g[0], g[1], g[2]]
}

fn options(s: &Spec) -> Options {
    Options {
        gravity: Some(gravity(s)),
        ..Options::new("shoulder", "elbow")
    }
}

fn problems(e: UrdfError) -> Vec<String> {
    match e {
        UrdfError::Invalid(p) => p,
        other => panic!("expected a list of problems, got {other}"),
    }
}

#[test]
fn a_urdf_of_known_parameters_gives_them_back() {
    let s = Spec::default();
    let got = import(&urdf(&s), &options(&s)).unwrap();
    let (p, want) = (got.params, arm());
    let pairs = [
        ("l1", p.l1, want.l1),
        ("l2", p.l2, want.l2),
        ("lc1", p.lc1, want.lc1),
        ("lc2", p.lc2, want.lc2),
        ("b1", p.b1, want.b1),
        ("b2", p.b2, want.b2),
        ("m1", p.m1, want.m1),
        ("m2", p.m2, want.m2),
        ("i1", p.i1, want.i1),
        ("i2", p.i2, want.i2),
        ("d1", p.d1, want.d1),
        ("d2", p.d2, want.d2),
        ("g0", p.g0, want.g0),
    ];
    for (name, a, b) in pairs {
        assert!((a - b).abs() < 1e-12, "{name}: {a} against {b}");
    }
    assert_eq!((p.jm1, p.jm2), (0.0, 0.0), "a URDF has no rotor inertia");
    assert_eq!(got.model, "two-link-general");
    assert_eq!(got.q_sign, [1.0, 1.0]);
    assert!(
        got.q_offset.iter().all(|o| o.abs() < 1e-12),
        "{:?}",
        got.q_offset
    );
    assert_eq!(got.tip, "tool");
    assert_eq!(
        got.bodies,
        [
            vec!["link1".to_string()],
            vec!["link2".into(), "tool".into()]
        ]
    );
    assert!(got.axis_tilt < 1e-12 && got.gravity_tilt < 1e-12);
    // Limits: the shoulder's range and speed; the elbow's zero range is said, not used.
    assert_eq!(got.q_limits[0], [Some(-1.0), Some(2.0)]);
    assert_eq!(got.q_limits[1], [None, None]);
    assert_eq!(got.velocity_limits, [Some(3.0), None]);
    assert_eq!(got.coulomb, [0.2, 0.0]);
    assert!(
        got.notes
            .iter()
            .any(|n| n.contains("'elbow'") && n.contains("no range"))
    );
}

#[test]
fn the_mapping_follows_where_the_links_point_at_zero() {
    // The shoulder turned by +0.4 rad and the elbow by −0.9 rad in the URDF's own zero:
    // written as fixed rotations before each joint, they are the offsets.
    let s = Spec::default();
    let text = urdf(&s)
        .replace(
            r#"<origin xyz="0 0 0.05"/>"#,
            r#"<origin xyz="0 0 0.05" rpy="0 0 0.4"/>"#,
        )
        .replace(r#"rpy="0.0 0.0 0.0"/><axis"#, r#"rpy="0 0 -0.9"/><axis"#);
    let got = import(&text, &options(&s)).unwrap();
    assert!((got.q_offset[0] - 0.4).abs() < 1e-12, "{:?}", got.q_offset);
    assert!((got.q_offset[1] + 0.9).abs() < 1e-12, "{:?}", got.q_offset);
    assert!((got.params.b2 - arm().b2).abs() < 1e-12);
}

#[test]
fn an_antiparallel_elbow_flips_the_sign_of_q2() {
    let s = Spec {
        elbow_axis: [0.0, 0.0, -1.0],
        ..Spec::default()
    };
    let text = urdf(&s).replace(
        r#"<limit lower="0" upper="0" effort="0" velocity="0"/>"#,
        r#"<limit lower="0.2" upper="1.5" effort="0" velocity="0"/>"#,
    );
    let got = import(&text, &options(&s)).unwrap();
    assert_eq!(got.q_sign, [1.0, -1.0]);
    assert!((got.params.i2 - arm().i2).abs() < 1e-12);
    // q2 = −q2_urdf (+ an offset of ~1e-16): the limits swap ends.
    let [Some(lo), Some(hi)] = got.q_limits[1] else {
        panic!("{:?}", got.q_limits)
    };
    assert!(
        (lo + 1.5).abs() < 1e-12 && (hi + 0.2).abs() < 1e-12,
        "{lo} {hi}"
    );
}

#[test]
fn centres_of_mass_on_the_axes_make_a_two_link_arm() {
    let s = Spec::default();
    let text = urdf(&s)
        .replace(
            &format!("{:?} {:?} 0.02", arm().lc1, arm().b1),
            &format!("{:?} 0 0.02", arm().lc1),
        )
        .replace(
            &format!("{:?} {:?} -0.01", arm().lc2, arm().b2),
            &format!("{:?} 0 -0.01", arm().lc2),
        );
    let got = import(&text, &options(&s)).unwrap();
    assert_eq!(got.model, "two-link");
    assert_eq!((got.params.b1, got.params.b2), (0.0, 0.0));
}

#[test]
fn rounded_rotations_pass_and_real_tilts_do_not() {
    let tilted = |t: f64| Spec {
        elbow_rpy: [t, 0.0, 0.0],
        ..Spec::default()
    };
    let s = tilted(3.7e-6); // what rpy = "1.5708" carries
    let got = import(&urdf(&s), &options(&s)).unwrap();
    assert!((got.axis_tilt - 3.7e-6).abs() < 1e-12, "{}", got.axis_tilt);
    let s = tilted(1e-3);
    let p = problems(import(&urdf(&s), &options(&s)).unwrap_err());
    assert!(
        p.iter().any(
            |m| m.contains("'shoulder' and 'elbow' are not parallel") && m.contains("1.000e-3")
        ),
        "{p:?}"
    );
}

#[test]
fn gravity_along_the_axes_or_out_of_the_plane_is_refused() {
    let s = Spec::default();
    let [r, pi, y] = s.mount_rpy;
    let along = Rotation3::from_euler_angles(r, pi, y) * Vector3::new(0.0, 0.0, -9.81);
    let opts = Options {
        gravity: Some([along[0], along[1], along[2]]),
        ..options(&s)
    };
    let p = problems(import(&urdf(&s), &opts).unwrap_err());
    assert!(
        p.iter().any(|m| m.contains("along the joints' axes")),
        "{p:?}"
    );
    let tilted = Rotation3::from_euler_angles(r, pi, y) * Vector3::new(0.0, -9.81, -2.0);
    let opts = Options {
        gravity: Some([tilted[0], tilted[1], tilted[2]]),
        ..options(&s)
    };
    let p = problems(import(&urdf(&s), &opts).unwrap_err());
    assert!(
        p.iter().any(|m| m.contains("out of the plane of motion")),
        "{p:?}"
    );
    // No gravity is a horizontal arm: g0 = 0.
    let opts = Options {
        gravity: Some([0.0; 3]),
        ..options(&s)
    };
    assert_eq!(import(&urdf(&s), &opts).unwrap().params.g0, 0.0);
}

#[test]
fn a_prismatic_joint_is_refused() {
    let s = Spec {
        elbow_type: "prismatic",
        ..Spec::default()
    };
    let p = problems(import(&urdf(&s), &options(&s)).unwrap_err());
    assert!(
        p.iter().any(|m| m.contains("joint 'elbow' is prismatic")),
        "{p:?}"
    );
}

#[test]
fn a_missing_inertial_is_refused() {
    let s = Spec {
        link2_inertial: false,
        ..Spec::default()
    };
    let p = problems(import(&urdf(&s), &options(&s)).unwrap_err());
    assert!(
        p.iter()
            .any(|m| m.contains("joint 'elbow' moves no mass") && m.contains("'link2'")),
        "{p:?}"
    );
}

#[test]
fn a_chain_that_does_not_exist_is_refused() {
    let s = Spec::default();
    let swapped = Options {
        joints: ["elbow".into(), "shoulder".into()],
        ..options(&s)
    };
    let p = problems(import(&urdf(&s), &swapped).unwrap_err());
    assert!(
        p[0].contains("no chain from joint 'elbow' to joint 'shoulder'"),
        "{p:?}"
    );
    // Both unknown joints are named at once.
    let unknown = Options {
        joints: ["hip".into(), "knee".into()],
        ..options(&s)
    };
    let p = problems(import(&urdf(&s), &unknown).unwrap_err());
    assert!(
        p.len() == 2 && p[0].contains("'hip'") && p[1].contains("'knee'"),
        "{p:?}"
    );
    let bad_tip = Options {
        tip: Some("link1".into()),
        ..options(&s)
    };
    let p = problems(import(&urdf(&s), &bad_tip).unwrap_err());
    assert!(p[0].contains("does not move with joint 'elbow'"), "{p:?}");
}

#[test]
fn not_a_urdf_is_a_parse_error() {
    let s = Spec::default();
    assert!(matches!(
        import("<robot><link", &options(&s)),
        Err(UrdfError::Parse(_))
    ));
}

#[test]
fn deep_nesting_is_refused_before_the_parser_recurses() {
    let s = Spec::default();
    let n = 200_000;
    let text = format!(
        "<robot name=\"x\">{}{}</robot>",
        "<a>".repeat(n),
        "</a>".repeat(n)
    );
    match import(&text, &options(&s)) {
        Err(UrdfError::Parse(m)) => assert!(m.contains("nest deeper than 64"), "{m}"),
        other => panic!("{other:?}"),
    }
    // Comments, quoted '>' and self-closing tags do not count.
    let fine = urdf(&s).replace(
        "<robot name=\"test_arm\">",
        "<robot name=\"test_arm\"><!-- <a><b><c> --><link name=\"x>y\"/>",
    );
    assert!(import(&fine, &options(&s)).is_err_and(|e| !e.to_string().contains("nest")));
    assert!(import(&urdf(&s), &options(&s)).is_ok());
}

#[test]
fn a_cycle_of_joints_is_refused() {
    let s = Spec::default();
    let text = urdf(&s).replace(
        "</robot>",
        r#"<link name="p"/><link name="r"/>
  <joint name="pr" type="fixed"><parent link="p"/><child link="r"/></joint>
  <joint name="rp" type="fixed"><parent link="r"/><child link="p"/></joint>
</robot>"#,
    );
    let p = problems(import(&text, &options(&s)).unwrap_err());
    assert!(p[0].contains("make a cycle"), "{p:?}");
}

#[test]
fn a_one_sided_limit_keeps_its_end() {
    let s = Spec::default();
    // URDF 1.2: an omitted lower limit is none (before 1.2 it is 0).
    let text = urdf(&s)
        .replace(r#"lower="-1" upper="2""#, r#"upper="2""#)
        .replace(
            r#"<robot name="test_arm">"#,
            r#"<robot name="test_arm" version="1.2">"#,
        );
    let got = import(&text, &options(&s)).unwrap();
    assert_eq!(got.q_limits[0], [None, Some(2.0)]);
}

#[test]
fn a_centre_of_mass_behind_its_joint_is_an_arm() {
    let s = Spec::default();
    let p = arm();
    let text = urdf(&s).replace(
        &format!("{:?} {:?} 0.02", p.lc1, p.b1),
        &format!("-0.05 {:?} 0.02", p.b1),
    );
    let got = import(&text, &options(&s)).unwrap();
    assert!((got.params.lc1 + 0.05).abs() < 1e-12, "{}", got.params.lc1);
    assert_eq!(
        got.params.check(|_, _, _| {}),
        0,
        "a counterweighted link is valid"
    );
}

#[test]
fn repeated_names_are_refused() {
    let s = Spec::default();
    let text = urdf(&s)
        .replace(r#"<joint name="tool_joint""#, r#"<joint name="elbow""#)
        .replace(
            r#"<link name="tool"/>"#,
            r#"<link name="tool"/><link name="link2"/>"#,
        );
    let p = problems(import(&text, &options(&s)).unwrap_err());
    assert!(
        p.iter()
            .any(|m| m.contains("more than one joint named 'elbow'")),
        "{p:?}"
    );
    assert!(
        p.iter()
            .any(|m| m.contains("more than one link named 'link2'")),
        "{p:?}"
    );
}

/// The test URDF with a wrist after the elbow and a finger on it whose joint has `mimic`.
fn with_wrist(s: &Spec, mimic: &str) -> String {
    urdf(s).replace(
        r#"<joint name="tool_joint" type="fixed"><parent link="link2"/><child link="tool"/>"#,
        &format!(
            r#"<joint name="wrist" type="revolute"><parent link="link2"/><child link="hand"/>
    <origin xyz="0.1 0 0"/><axis xyz="0 0 1"/></joint>
  <link name="hand"><inertial><origin xyz="0.05 0 0"/><mass value="0.5"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial></link>
  <link name="finger"/>
  <joint name="finger_joint" type="revolute"><parent link="hand"/><child link="finger"/>
    <origin xyz="0.02 0 0"/><axis xyz="0 0 1"/>{mimic}</joint>
  <joint name="tool_joint" type="fixed"><parent link="link2"/><child link="tool"/>"#
        ),
    )
}

#[test]
fn a_mimic_of_a_moving_joint_is_refused_and_of_a_locked_one_follows_it() {
    let s = Spec::default();
    let opts = Options {
        tip: Some("tool".into()),
        ..options(&s)
    };
    let p = problems(import(&with_wrist(&s, r#"<mimic joint="elbow"/>"#), &opts).unwrap_err());
    assert!(
        p.iter()
            .any(|m| m.contains("mimics 'elbow', so it moves with it")),
        "{p:?}"
    );
    let locked = Options {
        locks: vec![("wrist".into(), 0.5)],
        ..opts.clone()
    };
    let got = import(
        &with_wrist(&s, r#"<mimic joint="wrist" multiplier="2" offset="0.1"/>"#),
        &locked,
    )
    .unwrap();
    assert!(
        got.notes
            .iter()
            .any(|n| n.contains("'finger_joint' mimics 'wrist': locked at 1.1")),
        "{:?}",
        got.notes
    );
    let p = problems(
        import(
            &with_wrist(&s, r#"<mimic joint="wrist"/>"#),
            &Options {
                locks: vec![("finger_joint".into(), 0.3)],
                ..opts
            },
        )
        .unwrap_err(),
    );
    assert!(
        p.iter().any(|m| m.contains("lock that one instead")),
        "{p:?}"
    );
}

#[test]
fn an_inertia_no_rigid_body_has_is_refused() {
    let s = Spec::default();
    let text = urdf(&s).replacen(r#"ixx="0.02""#, r#"ixx="-0.02""#, 1);
    let p = problems(import(&text, &options(&s)).unwrap_err());
    assert!(
        p.iter()
            .any(|m| m.contains("link 'link1'") && m.contains("negative principal moment")),
        "{p:?}"
    );
}

#[test]
fn visuals_the_import_does_not_read_do_not_refuse_an_arm() {
    // urdf-rs wants a filename in every <texture>; urdfdom does not, nor does the import.
    let s = Spec::default();
    let text = urdf(&s).replace(
        r#"<link name="link1">"#,
        r#"<link name="link1"><visual><geometry><box size="1 1 1"/></geometry><material name="m"><texture/></material></visual>"#,
    );
    assert!(import(&text, &options(&s)).is_ok());
}

#[test]
fn stiff_damping_is_refused_with_what_to_do() {
    let s = Spec::default();
    let text = urdf(&s).replace(
        &format!(r#"damping="{:?}" friction"#, arm().d1),
        r#"damping="1e5" friction"#,
    );
    let base = scenario::ScenarioFile::default();
    let e = urdf_arm::import_scenario(&text, &options(&s), &base, "test").unwrap_err();
    let m = e.to_string();
    assert!(
        m.contains("rates.plant_substeps ≥") && m.contains("h λ < 2.5"),
        "{m}"
    );
}

#[test]
fn the_base_task_moves_the_same_joints_on_any_arm() {
    // An arm of other proportions than the base's: the base's pixel target would be out
    // of its reach; the move carried over in joint space is not.
    let s = Spec::default();
    let text = urdf(&s).replace(
        &format!(r#"<origin xyz="{:?} 0 0.04"/>"#, arm().l2),
        r#"<origin xyz="0.05 0 0.04"/>"#,
    );
    let base = scenario::ScenarioFile::default();
    let imported = urdf_arm::import_scenario(&text, &options(&s), &base, "test").unwrap();
    let built = scenario::Scenario::from_toml(&imported.text).unwrap();
    built.dry_run().unwrap();
    assert!(
        imported
            .notes
            .iter()
            .any(|n| n.contains("the base's move in joint space"))
    );
}
