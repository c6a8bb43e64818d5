//! The cascaded autopilot landing the Aerosonde on perfect estimates (the truth): the control
//! laws alone, before vision is in the loop. The default approach (1.5 km, 3 deg, 25 m/s, a
//! 2 m/s crosswind, light Dryden turbulence) over eight turbulence seeds.

use alight_control::cascade::{Estimate, Gains, Guidance};
use alight_sim::fixed_wing::Airframe;
use alight_sim::landing::{
    campaign_draw, fly, fly_in, true_estimate, Aerosonde, Approach, Cascade, Dynamics, Flight,
    Outcome,
};

fn land(seed: u64, guidance: Guidance) -> Flight {
    let a = Airframe::aerosonde();
    let ap = Approach {
        seed,
        ..Approach::default()
    };
    fly(&a, &ap, guidance, Gains::default(), |_, s, va| {
        Some(true_estimate(s, va))
    })
    .expect("the approach trims")
}

#[test]
fn the_scheduled_cascade_lands_in_turbulence() {
    for seed in 1..=8 {
        let f = land(seed, Guidance::Scheduled);
        let td = f.touchdown.expect("touches down");
        eprintln!(
            "seed {seed}: {:?}, along {:.1} m, lateral {:.2} m, sink {:.2} m/s, bank {:.2} deg, \
             max bank last 100 m {:.2} deg",
            f.outcome,
            td.along_m,
            td.lateral_m,
            td.sink_rate_mps,
            td.bank_deg,
            f.max_abs_bank_last_100m_deg
        );
        assert_eq!(f.outcome, Outcome::Landed, "seed {seed}");
        assert!(
            (100.0..=400.0).contains(&td.along_m),
            "seed {seed}: along {}",
            td.along_m
        );
        assert!(
            td.sink_rate_mps <= 1.5,
            "seed {seed}: sink {}",
            td.sink_rate_mps
        );
        // measured over these seeds: lateral within 1.9 m, bank within 4.6 deg over the last
        // 100 m (the 3 m and 5 deg); steering the ground track, not the heading, took
        // the lateral from 3.9 m, the stiffer bank loop the bank from 6.8 deg
        assert!(
            td.lateral_m.abs() <= 2.5,
            "seed {seed}: lateral {}",
            td.lateral_m
        );
        assert!(f.max_abs_bank_last_100m_deg <= 5.0, "seed {seed}");
    }
}

#[test]
fn the_document_cascade_has_no_flare_and_lands_short_and_hard() {
    // document 000's constant-gain angle loops track the 3 deg line into the threshold: no
    // flare, so the aircraft meets the ground at the glide's sink rate, short of the aim; and
    // the lateral loop's gain grows as the distance shrinks, so it rolls hard before touchdown
    // (the oscillation the document reports; measured: 26.7 deg of bank at touchdown)
    for seed in [1, 2] {
        let doc = land(seed, Guidance::Document);
        let ours = land(seed, Guidance::Scheduled);
        let (d, o) = (doc.touchdown.unwrap(), ours.touchdown.unwrap());
        eprintln!("seed {seed}: document {:?} {d:?}", doc.outcome);
        assert!(
            d.along_m < o.along_m - 50.0,
            "document lands at {} m",
            d.along_m
        );
        assert!(
            d.sink_rate_mps > o.sink_rate_mps + 0.4,
            "sink {} vs {}",
            d.sink_rate_mps,
            o.sink_rate_mps
        );
        assert!(doc.max_abs_bank_last_100m_deg > 2.0 * ours.max_abs_bank_last_100m_deg);
        assert_eq!(doc.outcome, Outcome::Crash);
    }
}

#[test]
fn vision_lost_for_too_long_goes_around_instead_of_landing_blind() {
    // the estimates stop being fixed 700 m out (their age grows): past the allowed coast the
    // approach is abandoned and the aircraft climbs back out, it does not descend blind
    let a = Airframe::aerosonde();
    let ap = Approach::default();
    let mut last_fix = 0.0;
    let f = fly(
        &a,
        &ap,
        Guidance::Scheduled,
        Gains::default(),
        |t, s, va| {
            let mut e = true_estimate(s, va);
            if -s.position.x > 700.0 {
                last_fix = t;
            }
            e.fix_age_s = t - last_fix;
            Some(e)
        },
    )
    .unwrap();
    assert_eq!(f.outcome, Outcome::GoAround);
    assert!(f.touchdown.is_none());
    let lowest = f
        .log
        .iter()
        .map(|k| -k.state.position.z)
        .fold(f64::INFINITY, f64::min);
    assert!(lowest > 20.0, "went down to {lowest} m");
}

#[test]
fn in_a_strong_crosswind_it_lands_crabbed_and_a_decrab_drifts_downwind() {
    // a 5 m/s crosswind at 25 m/s is an 11 deg crab. Turned onto the runway's axis in the
    // flare, the aircraft must hold the sideslip with a wing low, and 3 deg of bank holds about
    // 2 deg of it: the decrab (from the flare's 4 m) drifts downwind and rolls (measured over
    // these seeds: 1.9-2.9 m right, bank 4.9-5.3 deg over the last 100 m); landing crabbed (the
    // default) keeps to the centreline with the wings nearly level (0-0.4 m, 0.9-1.8 deg)
    let a = Airframe::aerosonde();
    let fly_with = |seed: u64, decrab_height_m: f64| {
        let ap = Approach {
            seed,
            wind_ned: nalgebra::Vector3::new(0.0, 5.0, 0.0),
            ..Approach::default()
        };
        let gains = Gains {
            decrab_height_m,
            ..Gains::default()
        };
        fly(&a, &ap, Guidance::Scheduled, gains, |_, s, va| {
            Some(true_estimate(s, va))
        })
        .expect("the approach trims")
    };
    for seed in 1..=4 {
        let crabbed = fly_with(seed, Gains::default().decrab_height_m);
        let decrabbed = fly_with(seed, Gains::default().flare_height_m);
        let (c, d) = (crabbed.touchdown.unwrap(), decrabbed.touchdown.unwrap());
        eprintln!(
            "seed {seed}: crabbed lateral {:.2} m heading {:.1} deg bank {:.1}; decrabbed \
             lateral {:.2} m heading {:.1} deg bank {:.1}",
            c.lateral_m,
            c.heading_deg,
            crabbed.max_abs_bank_last_100m_deg,
            d.lateral_m,
            d.heading_deg,
            decrabbed.max_abs_bank_last_100m_deg
        );
        assert_eq!(crabbed.outcome, Outcome::Landed, "seed {seed}");
        assert!(c.lateral_m.abs() <= 1.5, "seed {seed}: {}", c.lateral_m);
        assert!(crabbed.max_abs_bank_last_100m_deg <= 4.0, "seed {seed}");
        // the wind blows east: downwind is right
        assert!(d.lateral_m > c.lateral_m + 1.0, "seed {seed}");
        assert!(
            d.heading_deg.abs() < c.heading_deg.abs() - 3.0,
            "seed {seed}"
        );
    }
}

#[test]
fn on_perfect_estimates_every_campaign_draw_lands_within_the_limits() {
    // the control laws alone over the draws of four 100-run campaigns (start offsets of +-100 m
    // and +-30 m, crosswinds up to 5 m/s, light turbulence): what is left of a campaign's
    // dispersion once vision is out. Measured: 110-245 m past the threshold (180 +- 22 m),
    // within 0.5 m of the centreline, sink at most 1.05 m/s. Before the height loop's damping
    // (on the climb rate against the path's) the shortest was 93.5 m at 1.42 m/s, sagging under
    // the path; the 0.15 m/s touchdown sink (was 0.3) took the p99 sink from 1.09 to 1.0 m/s
    let a = Airframe::aerosonde();
    let mut along = Vec::new();
    for seed in 1..=4 {
        for i in 0..100 {
            let (ap, _) = campaign_draw(&Approach::default(), seed, i);
            let f = fly(
                &a,
                &ap,
                Guidance::Scheduled,
                Gains::default(),
                |_, s, va| Some(true_estimate(s, va)),
            )
            .expect("the approach trims");
            let td = f.touchdown.expect("touches down");
            let what = format!("seed {seed} run {i}: {:?} {td:?}", f.outcome);
            assert_eq!(f.outcome, Outcome::Landed, "{what}");
            assert!((105.0..=300.0).contains(&td.along_m), "{what}");
            assert!(td.lateral_m.abs() <= 1.0, "{what}");
            assert!(td.sink_rate_mps <= 1.2, "{what}");
            assert!(f.max_abs_bank_last_100m_deg <= 5.0, "{what}");
            along.push(td.along_m);
        }
    }
    let mean = along.iter().sum::<f64>() / along.len() as f64;
    let sd = (along.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / along.len() as f64).sqrt();
    eprintln!("touchdown {mean:.1} +- {sd:.1} m past the threshold");
    assert!(sd < 24.0, "dispersion {sd} m");
}

/// The truth as the estimate until `fail_at_s`, then a failure (as when frames stop coming).
struct FailingAt {
    fail_at_s: f64,
    now_s: f64,
}

impl alight_sim::landing::Estimator for FailingAt {
    fn estimate(&mut self, t: f64, s: &alight_sim::fixed_wing::State, va: f64) -> Option<Estimate> {
        self.now_s = t;
        Some(true_estimate(s, va))
    }

    fn failure(&mut self) -> Option<alight_sim::SimError> {
        (self.now_s >= self.fail_at_s).then(|| alight_sim::SimError::Link {
            reason: "gone".into(),
        })
    }
}

#[test]
fn a_flight_that_stops_returns_what_was_flown_until_then() {
    // a failure ends the flight with its reason, the time it came and the log so far, so that
    // the log is written all the same
    let a = Airframe::aerosonde();
    let ap = Approach::default();
    let mut model = Aerosonde::new(&a);
    let start = model.start(&ap).expect("trims");
    let est = FailingAt {
        fail_at_s: 10.0,
        now_s: 0.0,
    };
    let mut pilot = Cascade::from_start(&start, &ap, Guidance::Scheduled, Gains::default(), est);
    let stopped = fly_in(&mut model, &ap, &mut pilot).expect_err("the estimator failed");
    assert!(matches!(stopped.error, alight_sim::SimError::Link { .. }));
    assert!(
        (stopped.at_s - 10.0).abs() <= 1.0 / ap.control_hz + 1e-9,
        "{}",
        stopped.at_s
    );
    let last = stopped.log.last().expect("a log");
    assert!((last.time_s - stopped.at_s).abs() < 1e-9);
    assert_eq!(
        stopped.log.len(),
        (stopped.at_s * ap.control_hz).round() as usize
    );
    // it flew: 10 s at about 25 m/s towards the runway
    let first = &stopped.log[0];
    let flown = last.state.position.x - first.state.position.x;
    assert!((200.0..=300.0).contains(&flown), "{flown} m");
    assert_eq!(
        stopped.to_string(),
        format!("the flight stopped at {:.2} s", stopped.at_s)
    );
}
