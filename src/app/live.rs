//! `spillsense fly-sim`, `live` and `replay` as library functions (the binary only
//! parses and prints; see [`crate::live`]).
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::AppError;
use crate::live::sim::FlySimOptions;
use crate::live::{self, Session};
use crate::scenario::Scenario;

/// `fly-sim`'s options from its flags; `silent` entries are `UAV:T1:T2` (UAV 1-based, s).
pub fn fly_sim_options(
    speed: f64,
    drop: f64,
    (nack_first, ignore_first, legacy_request, ardupilot_home): (bool, bool, bool, bool),
    silent: &[String],
    seed: u64,
    truth: Option<PathBuf>,
    signing_key: Option<&Path>,
) -> Result<FlySimOptions, AppError> {
    if !(speed.is_finite() && speed > 0.0) {
        return Err(AppError::Invalid(format!(
            "--speed {speed}: must be positive"
        )));
    }
    if !(0.0..1.0).contains(&drop) {
        return Err(AppError::Invalid(format!(
            "--drop {drop}: must lie in [0, 1)"
        )));
    }
    let silent = silent
        .iter()
        .map(|s| {
            let f: Vec<&str> = s.split(':').collect();
            let bad = || {
                AppError::Invalid(format!(
                    "--silent `{s}`: expected UAV:T1:T2, e.g. 2:100:160"
                ))
            };
            if f.len() != 3 {
                return Err(bad());
            }
            let u: usize = f[0].parse().map_err(|_| bad())?;
            let (a, b): (f64, f64) = (
                f[1].parse().map_err(|_| bad())?,
                f[2].parse().map_err(|_| bad())?,
            );
            if u == 0 || !(a < b) {
                return Err(bad());
            }
            Ok((u - 1, a, b))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let signing_key = signing_key
        .map(live::read_signing_key)
        .transpose()
        .map_err(AppError::Invalid)?;
    Ok(FlySimOptions {
        speed,
        drop,
        faults: live::sim::autopilot::ReceiverFaults {
            legacy_request,
            nack_first,
            ignore_first,
            nack_fence: false,
        },
        ardupilot_home,
        silent,
        seed,
        truth,
        t_stop: None,
        signing_key,
        boot_offset_s: Vec::new(),
        sensor_component: None,
        arm_at: Vec::new(),
    })
}

/// `fly-sim --boot-offset S[,S…] --sensor-component ID:S --arm-at UAV:T`: the
/// vehicles' boot clocks and when they arm. The offsets themselves are checked when
/// the fleet starts (it knows the UAVs).
pub fn fly_sim_vehicle_flags(
    opts: &mut FlySimOptions,
    boot_offset_s: &[f64],
    sensor_component: Option<&str>,
    arm_at: &[String],
) -> Result<(), AppError> {
    opts.boot_offset_s = boot_offset_s.to_vec();
    opts.arm_at = arm_at
        .iter()
        .map(|a| {
            let bad = || {
                AppError::Invalid(format!(
                    "--arm-at `{a}`: expected UAV:T (UAV from 1, t ≥ 0 s), e.g. 2:60"
                ))
            };
            let (u, t) = a.split_once(':').ok_or_else(bad)?;
            let u: usize = u.parse().map_err(|_| bad())?;
            let t: f64 = t.parse().map_err(|_| bad())?;
            if u == 0 || !(t.is_finite() && t >= 0.0) {
                return Err(bad());
            }
            Ok((u - 1, t))
        })
        .collect::<Result<_, _>>()?;
    opts.sensor_component = sensor_component
        .map(|text| {
            let bad = || {
                AppError::Invalid(format!(
                    "--sensor-component `{text}`: expected ID:S (component id 1–255, boot s before t = 0), e.g. 191:1200"
                ))
            };
            let (id, b) = text.split_once(':').ok_or_else(bad)?;
            let component_id: u8 = id.parse().map_err(|_| bad())?;
            let boot_offset_s: f64 = b.parse().map_err(|_| bad())?;
            if component_id == 0 {
                return Err(bad());
            }
            Ok(crate::live::sim::SensorComponent {
                component_id,
                boot_offset_s,
            })
        })
        .transpose()?;
    Ok(())
}

/// Median and worst of a list (ms).
pub fn median_worst(v: &[u64]) -> Option<(u64, u64)> {
    let mut v = v.to_vec();
    v.sort_unstable();
    Some((*v.get(v.len() / 2)?, *v.last()?))
}

/// What `live` and `replay` print.
pub fn session_report(s: &Session, out: &Path) -> String {
    let mut r = String::new();
    let _ = writeln!(
        r,
        "observer at t = {:.1} s; θ̂ = {:?}",
        s.k_obs_t(),
        s.theta_hat()
    );
    let lat: Vec<u64> = s
        .latency
        .iter()
        .filter_map(|(_, a, b)| b.map(|b| b - a))
        .collect();
    if let Some((m, w)) = median_worst(&lat) {
        let _ = writeln!(
            r,
            "planning latency (D_t boundary → last MISSION_ACK): median {m} ms, worst {w} ms over {} plans",
            lat.len()
        );
    }
    for (k, v) in &s.counters.0 {
        let _ = writeln!(r, "  {k}: {v}");
    }
    let (bytes, file) = s.largest_write();
    let _ = writeln!(
        r,
        "largest single write while flying: {bytes} bytes ({file})"
    );
    let (bytes, file) = s.largest_write_at_end();
    if bytes > 0 {
        let _ = writeln!(r, "written once at the end: {file}, {bytes} bytes");
    }
    let _ = writeln!(r, "outputs in {}", out.display());
    r
}

/// `spillsense live SCENARIO --out DIR`.
pub fn live(s: &Scenario, out: &Path, _show_progress: bool) -> Result<String, AppError> {
    let stop = std::sync::atomic::AtomicBool::new(false);
    let session =
        live::run_live(s, out, &live::LiveOptions::default(), &stop).map_err(AppError::Invalid)?;
    Ok(session_report(&session, out))
}

/// `spillsense replay LOG --out DIR`.
pub fn replay(log: &Path, out: &Path) -> Result<String, AppError> {
    let r = live::replay(log, out).map_err(AppError::Invalid)?;
    let mut text = format!(
        "replayed {} events; {} budget-limited plans taken from the log; {} re-computed plans differed{}\n",
        r.events,
        r.reused,
        r.diverged.len(),
        if r.diverged.is_empty() { String::new() } else { format!(" (replans {:?})", r.diverged) }
    );
    text.push_str(&session_report(&r.session, out));
    Ok(text)
}
