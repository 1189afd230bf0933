//! The `vicon-align` tool body: options in, the IMU stream and the mocap file read, the
//! records written, the report out. The steps of [`align_with`], each a function here or
//! in `pass2`: the two inputs read at once (`read_inputs`), the IMU's median interval and
//! gap rule, the clock (`estimate_clock`), the IMU clock gaps listed (`list_clock_gaps`),
//! one record per covered mocap frame (`pass2::write_frames`), the report (`make_report`).

use std::io::{BufRead, Write};
use std::path::Path;

use imutraj_core::cli::{self, LineMap};
use imutraj_core::error::{Error, Result};
use imutraj_core::schema;
use imutraj_core::spill::{Spill, SpillWriter};
use imutraj_core::stream::{Reader, Writer};
use imutraj_core::twopass::{FirstPass, SecondPass};
use imutraj_math::gap::GapRule;
use imutraj_math::median::MedianDt;

use super::drift;
use super::markers::vec3_text;
use super::mocap::{self, Mocap};
use super::ondisk::OnDisk;
use super::options::{self, Options};
use super::pairing;
use super::pass2::{self, Frames};
use super::report::{ClockGap, Report};

/// Run the tool on an IMU stream (`input`, `None` = stdin), writing to stdout and, with
/// `opts.report`, the report file; returns the report.
pub fn run(input: Option<&Path>, opts: &Options) -> Result<Report> {
    let reader = cli::reader(input)?;
    let mut w = cli::stdout_writer();
    let report = align_with(opts, reader, cli::rereadable(input), &mut w)?;
    w.flush()?;
    if let Some(p) = &opts.report {
        cli::write_json(p, &report)?;
    }
    Ok(report)
}

/// Align an IMU stream with the mocap file of `opts`; returns the report.
pub fn align<R: BufRead, W: Write>(opts: &Options, imu: Reader<R>, out: &mut Writer<W>) -> Result<Report> {
    align_with(opts, imu, None, out)
}

/// [`align`], reading the IMU records a second time from `reread` (the IMU input's path, a
/// regular file) or, when `None`, from a temporary copy made in pass 1.
pub fn align_with<R: BufRead, W: Write>(
    opts: &Options,
    mut imu: Reader<R>,
    reread: Option<&Path>,
    out: &mut Writer<W>,
) -> Result<Report> {
    options::check(opts)?;
    let (mocap, pass1) = read_inputs(opts, &mut imu, reread);
    let mocap = mocap?;
    let Pass1 { g, n, t_first, t_last, median, lines, again } = pass1?;
    let imu_name = imu.name().to_owned();
    if n < 3 {
        return Err(Error::data_in(imu_name, format!("{n} IMU samples: at least 3 are needed")));
    }
    let imu_dt = median.finish(|f| g.each_step(f))?.unwrap_or(0.0);
    let rule = GapRule::new(opts.gap_factor, imu_dt);
    let data = OnDisk { mocap: &mocap, g: &g, t_first, t_last, gap: rule };
    let fit = estimate_clock(opts, &data, &imu_name)?;
    let pair = pairing::measure(&data, &mocap, mocap.lowpass.as_ref(), fit.mapping)
        .and_then(|p| pairing::check(&p, opts.max_residual).map(|()| p))
        .map_err(|e| e.in_input(imu_name.clone()))?;
    let (n_gaps, gap_list) = list_clock_gaps(&g, rule, fit.mapping)?;
    let imu = pass2::Imu { again: &again, name: &imu_name, g: &g, n, t_first, t_last, lines: &lines };
    // A rotation fitted from rates about one axis only is not determined (pairing.rs).
    let mount = (opts.mount && pair.decided && pair.axis_spread >= pairing::MIN_AXIS_SPREAD)
        .then_some(pair.cluster_to_sensor_q);
    let frames = pass2::write_frames(&imu, &mocap, fit.mapping, rule, mount, out)?;
    let mut rep = make_report(fit, pair, mocap, imu_dt, n, rule, (n_gaps, gap_list), frames);
    rep.mount_q = mount;
    Ok(rep)
}

/// IMU pass 1 output: `[t, gyr]` of every sample on disk, the count and span, the first
/// digit of the median interval, input lines and the records for pass 2.
struct Pass1 {
    g: Spill,
    n: usize,
    t_first: f64,
    t_last: f64,
    median: MedianDt,
    lines: LineMap,
    again: SecondPass,
}

/// The mocap file read and turned into reference frames on disk on a second thread while
/// this one reads the IMU (pass 1: times and gyroscope to a spill, records kept for pass 2).
fn read_inputs<R: BufRead>(
    opts: &Options,
    imu: &mut Reader<R>,
    reread: Option<&Path>,
) -> (Result<Mocap>, Result<Pass1>) {
    std::thread::scope(|sc| {
        let h = sc.spawn(|| mocap::read_mocap(opts));
        let p1 = read_imu(imu, reread);
        let m = h.join().unwrap_or_else(|_| Err(Error::data("internal error: the mocap reader panicked")));
        (m, p1)
    })
}

fn read_imu<R: BufRead>(imu: &mut Reader<R>, reread: Option<&Path>) -> Result<Pass1> {
    let mut keep = FirstPass::new(reread, "vicon-align")?;
    let mut g = SpillWriter::create("vicon-align-imu", 4)?;
    let mut median = MedianDt::default();
    let (mut t_first, mut t_last) = (f64::NAN, f64::NAN);
    let mut lines = LineMap::default();
    while let Some(rec) = imu.next_record()? {
        let mut gy = match rec.raw(schema::GYR).and_then(vec3_text) {
            Some(v) => v,
            None => rec.vec3(schema::GYR).map_err(|m| imu.err(m))?,
        };
        // A saturated sample (`sat: true`, imu-calibrate apply) does not measure the rate:
        // the clock search and the pairing check skip it (pass 2 still writes it as it is).
        if rec.raw(schema::SAT) == Some("true") {
            gy = [f64::NAN; 3];
        }
        let t = rec.f64(schema::T).map_err(|m| imu.err(m))?;
        if g.is_empty() {
            t_first = t;
        } else {
            median.push(t - t_last);
        }
        t_last = t;
        lines.push(g.len(), rec.line_no);
        g.push(&[t, gy[0], gy[1], gy[2]])?;
        keep.keep(&rec)?;
        imu.recycle(rec);
    }
    let again = keep.finish()?;
    let n = g.len();
    Ok(Pass1 { g: g.finish()?, n, t_first, t_last, median, lines, again })
}

/// Delay and drift from the cross-correlation of the angular-rate norms ([`drift`]).
fn estimate_clock(opts: &Options, data: &OnDisk, imu_name: &str) -> Result<drift::ClockFit> {
    let st = drift::Settings {
        window_s: opts.window_s,
        max_lag_s: opts.max_lag_s,
        drift: opts.drift,
        min_peak: opts.min_peak,
        max_second: opts.max_second,
    };
    drift::estimate(data, data.mocap.lowpass.as_ref(), &st).map_err(|e| e.in_input(imu_name.to_owned()))
}

/// IMU clock gaps: the count and the first 100, from the `[t, gyr]` spill.
fn list_clock_gaps(g: &Spill, rule: GapRule, m: drift::Mapping) -> Result<(usize, Vec<ClockGap>)> {
    let (mut n_gaps, mut list) = (0usize, Vec::new());
    let mut r = g.forward()?;
    let mut prev: Option<f64> = None;
    while let Some(v) = r.next_rec()? {
        if let Some(p) = prev
            && rule.is_gap(v[0] - p)
        {
            n_gaps += 1;
            if list.len() < 100 {
                list.push(ClockGap { t_imu: p, t_mocap: m.to_mocap(p), dt_s: v[0] - p });
            }
        }
        prev = Some(v[0]);
    }
    Ok((n_gaps, list))
}

#[allow(clippy::too_many_arguments)]
fn make_report(
    fit: drift::ClockFit,
    pairing: pairing::Pairing,
    mocap: Mocap,
    imu_dt: f64,
    n_imu: usize,
    rule: GapRule,
    (imu_gaps, imu_gap_list): (usize, Vec<ClockGap>),
    fr: Frames,
) -> Report {
    let m = fit.mapping;
    let frames_out = mocap.n - fr.before.frames - fr.after.frames;
    let peak = fit.windows.iter().map(|w| w.peak_correlation).fold(f64::INFINITY, f64::min);
    Report {
        delay_s: m.delay,
        drift_ppm: m.eps * 1e6,
        drift_estimated: fit.drift_estimated,
        peak_correlation: if peak.is_finite() { peak } else { fit.wide.peak_correlation },
        wide_search: fit.wide,
        windows: fit.windows,
        pairing,
        mount_q: None,
        mocap_source: mocap.source,
        mocap_rate_hz: 1.0 / mocap.h,
        imu_rate_hz: 1.0 / imu_dt,
        filter: mocap.filter,
        markers: mocap.markers,
        frames_in: mocap.n,
        frames_out,
        dropped_before: fr.before,
        dropped_after: fr.after,
        frames_without_ref: fr.no_ref,
        imu_records_in: n_imu,
        imu_gap_threshold_s: rule.threshold_s,
        imu_gaps,
        imu_gap_list,
        gap_frames: fr.gap_frames,
        sat_frames: fr.sat_frames,
    }
}
