//! `--method vqf | vqf-offline` inside [`super::Run`]: the segment (a task's first sample to
//! the next task's) is held as for rest-anchored, then VQF ([`crate::vqf`]) runs over it and
//! it is written in the task frame. The online filter is causal, so its `q` is what a
//! streaming filter started at the task's first sample would give; holding the segment only
//! lets both variants share the writer.

use nalgebra::Vector3;

use imutraj_core::error::Result;
use imutraj_math::rot;

use super::{Run, Seg};
use crate::{Method, VqfReport, vqf};

/// The nominal sampling time of a segment: the median of its steps (s); `None` for fewer
/// than two samples or no positive step.
fn nominal_step(t: &[f64]) -> Option<f64> {
    let mut d: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).filter(|d| *d > 0.0 && d.is_finite()).collect();
    if d.is_empty() {
        return None;
    }
    d.sort_by(f64::total_cmp);
    Some(d[d.len() / 2])
}

impl<W: std::io::Write> Run<'_, W> {
    /// Solve the held segment with VQF and write it.
    pub(super) fn finish_vqf(&mut self, seg: &mut Seg) -> Result<()> {
        let opt = self.opt;
        let held = std::mem::take(&mut seg.rest_held);
        let input = std::mem::take(&mut seg.rest_in);
        let t: Vec<f64> = input.iter().map(|x| x.t).collect();
        let gyr: Vec<Vector3<f64>> = input.iter().map(|x| x.gyr).collect();
        let acc: Vec<Vector3<f64>> = input.iter().map(|x| x.acc).collect();
        let Some(ts) = nominal_step(&t) else {
            // One sample: its attitude is the initial one.
            let qe: Vec<_> = input.iter().map(|_| seg.filter.attitude()).collect();
            return self.write_segment(seg, held, &qe, &acc);
        };
        // dt[k]: the step before sample k (the nominal one for the first).
        let dt: Vec<f64> = (0..t.len()).map(|k| if k == 0 { ts } else { t[k] - t[k - 1] }).collect();
        let p = vqf::Params::default();
        let (qe, bias, rest) = if opt.method == Method::VqfOffline {
            let o = vqf::offline(&gyr, &acc, &dt, ts, p);
            (o.q, o.bias, o.rest)
        } else {
            // From Valenti's attitude and the bias of the static period before the task (as
            // Madgwick), then VQF re-estimates the bias in every rest it detects.
            let mut f = vqf::Vqf::new(p, ts).with_start(seg.filter.attitude(), seg.bias);
            let (mut q, mut b, mut r) = (Vec::new(), Vec::new(), Vec::new());
            for k in 0..t.len() {
                f.update(&gyr[k], &acc[k], dt[k]);
                q.push(f.attitude());
                b.push(f.bias());
                r.push(f.rest());
            }
            (q, b, r)
        };
        if let (Some(b0), Some(b1)) = (bias.first(), bias.last()) {
            if opt.method == Method::VqfOffline {
                seg.rep.gyr_bias = rot::a3(b0);
                seg.rep.gyr_bias_subtracted = true;
                seg.rep.q0_earth = rot::arr(&qe[0]);
            }
            seg.rep.vqf = Some(VqfReport {
                ts,
                bias_first: rot::a3(b0),
                bias_last: rot::a3(b1),
                rest_samples: rest.iter().filter(|r| **r).count(),
            });
        }
        self.write_segment(seg, held, &qe, &acc)
    }
}
