//! JSBSim's c172p as alight's flight model ([`alight_sim::jsbsim`]), against geometry JSBSim
//! does not know: where the approach puts it, its positions against its own velocities in the
//! runway frame, a crosswind's drift, and lock-step repeatability.
//!
//! They need JSBSim's Python package, so they are ignored by `cargo test`; `.ci/run` runs them
//! with `ALIGHT_JSBSIM_PYTHON=<a venv's python> cargo test -p alight-sim --test jsbsim --
//! --ignored`.

use alight_control::Controls;
use alight_geometry::geodesy::{Geodetic, TangentFrame};
use alight_sim::fixed_wing::State;
use alight_sim::jsbsim::{Config, Jsbsim};
use alight_sim::landing::{start_height_m, start_position, Approach, Dynamics, Start};
use alight_sim::wind::Dryden;
use nalgebra::Vector3;
use std::path::PathBuf;

fn python() -> PathBuf {
    PathBuf::from(
        std::env::var("ALIGHT_JSBSIM_PYTHON")
            .expect("ALIGHT_JSBSIM_PYTHON: a Python that has `pip install jsbsim==1.3.3`"),
    )
}

/// PHNL 26R's threshold, landing west: a bearing that is not a cardinal axis of NED's.
fn runway() -> TangentFrame {
    TangentFrame::new(
        Geodetic::from_degrees(21.325244, -157.907094, 3.3),
        262f64.to_radians(),
    )
}

fn approach(wind_ned: Vector3<f64>, turbulence: Dryden, seed: u64) -> Approach {
    Approach {
        start_distance_m: 1500.0,
        airspeed: 33.0,
        wind_ned,
        turbulence,
        seed,
        ..Approach::default()
    }
}

fn started(ap: &Approach) -> (Jsbsim, Start) {
    let mut model = Jsbsim::open(Config::c172p(python(), runway())).expect("bridge");
    let start = model.start(ap).expect("trim");
    (model, start)
}

fn ground_velocity(s: &State) -> Vector3<f64> {
    s.attitude * s.velocity
}

#[test]
#[ignore = "needs JSBSim's Python package (ALIGHT_JSBSIM_PYTHON)"]
fn the_trimmed_start_is_where_the_approach_puts_it_on_its_glide_path() {
    let ap = approach(Vector3::zeros(), Dryden::calm(), 1);
    let (_, start) = started(&ap);
    let want = start_position(&ap, start_height_m(&ap));
    let err = (start.state.position - want).norm();
    assert!(
        err < 0.05,
        "start {:?} vs {want:?}: {err} m",
        start.state.position
    );
    let (roll, pitch, yaw) = start.state.attitude.euler_angles();
    assert!(
        yaw.to_degrees().abs() < 0.01,
        "heading {} deg",
        yaw.to_degrees()
    );
    assert!(
        roll.to_degrees().abs() < 0.5,
        "bank {} deg",
        roll.to_degrees()
    );
    // the flight path from the velocity over the ground: the glide's 3 deg down the centreline
    let v = ground_velocity(&start.state);
    let gamma = (-v.z).atan2(v.x.hypot(v.y)).to_degrees();
    assert!((gamma + 3.0).abs() < 0.02, "flight path {gamma} deg");
    assert!(v.y.abs() < 0.05, "{v:?}");
    // pitch = flight path + angle of attack, wings level
    assert!(
        (pitch - start.alpha + 3f64.to_radians()).abs() < 0.002,
        "pitch {} deg, alpha {} deg",
        pitch.to_degrees(),
        start.alpha.to_degrees()
    );
}

#[test]
#[ignore = "needs JSBSim's Python package (ALIGHT_JSBSIM_PYTHON)"]
fn its_positions_in_the_runway_frame_follow_its_velocities() {
    let ap = approach(Vector3::zeros(), Dryden::light(), 2);
    let (mut model, start) = started(&ap);
    let dt = 1.0 / ap.control_hz;
    let mut before = start.state;
    for i in 0..150 {
        let after = model.step(&start.controls, dt).expect("step");
        // trapezoidal: the mean of the two velocities over the step (JSBSim's sub-steps and
        // its turbulence make it exact only to second order)
        let moved = (ground_velocity(&before) + ground_velocity(&after)) * dt / 2.0;
        let err = (after.position - before.position - moved).norm();
        assert!(err < 0.01, "step {i}: {err} m off its velocity");
        before = after;
    }
}

#[test]
#[ignore = "needs JSBSim's Python package (ALIGHT_JSBSIM_PYTHON)"]
fn a_crosswind_in_the_runway_frame_blows_across_the_runway_and_turns_the_nose_into_it() {
    // 5 m/s blowing toward the runway frame's +y (from the left of the landing direction)
    let wind = Vector3::new(0.0, 5.0, 0.0);
    let ap = approach(wind, Dryden::calm(), 3);
    let (mut model, start) = started(&ap);
    let dt = 1.0 / ap.control_hz;
    let mut s = start.state;
    for i in 0..500 {
        s = model.step(&start.controls, dt).expect("step");
        // the air's speed past the aircraft is its ground velocity less the wind, in the
        // runway frame: a wind turned wrong into JSBSim's NED (along the runway, or the other
        // way) would miss it by metres a second
        let air = (ground_velocity(&s) - wind).norm();
        assert!(
            (air - model.airspeed()).abs() < 0.05,
            "step {i}: {air} vs JSBSim's {} m/s",
            model.airspeed()
        );
    }
    // held on its trim it weathervanes: the nose turns left, into the wind
    let yaw = s.attitude.euler_angles().2.to_degrees();
    assert!(yaw < -4.0 && yaw > -15.0, "heading {yaw} deg");
}

#[test]
#[ignore = "needs JSBSim's Python package (ALIGHT_JSBSIM_PYTHON)"]
fn the_same_start_and_seed_fly_the_same_flight_and_another_seed_does_not() {
    let fly = |seed: u64| {
        let ap = approach(Vector3::new(0.0, 2.0, 0.0), Dryden::light(), seed);
        let (mut model, start) = started(&ap);
        let mut s = start.state;
        for _ in 0..250 {
            s = model
                .step(&start.controls, 1.0 / ap.control_hz)
                .expect("step");
        }
        s
    };
    let a = fly(7);
    assert_eq!(a, fly(7));
    let b = fly(8);
    assert!((a.position - b.position).norm() > 0.01, "{a:?} {b:?}");
}

#[test]
#[ignore = "needs JSBSim's Python package (ALIGHT_JSBSIM_PYTHON)"]
fn a_command_that_is_not_finite_is_refused_not_flown() {
    let ap = approach(Vector3::zeros(), Dryden::calm(), 4);
    let (mut model, start) = started(&ap);
    let bad = Controls {
        elevator: f64::NAN,
        ..start.controls
    };
    let e = model.step(&bad, 0.02).expect_err("a NaN elevator");
    assert!(e.to_string().contains("not finite"), "{e}");
}

#[test]
fn a_python_that_is_not_there_is_a_clear_error() {
    let c = Config::c172p(PathBuf::from("/nonexistent/python3"), runway());
    let e = Jsbsim::open(c).map(|_| ()).expect_err("no interpreter");
    let text = e.to_string();
    assert!(
        text.contains("/nonexistent/python3") && text.contains("jsbsim"),
        "{text}"
    );
}
