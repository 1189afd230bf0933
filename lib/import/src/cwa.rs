//! Axivity AX3 / AX6 `.cwa` files (OpenMovement, open format: `Docs/ax3/cwa.h` and
//! `ax3-technical.md` of openmovementproject/openmovement). All little-endian.
//!
//! - a 1024-byte header block `MD`: byte 4 hardware type (0x64 AX6), byte 35 sensor config
//!   (AX6: low nibble n → gyro range 8000 / 2ⁿ dps; 0 or 0xff: accelerometer only), byte 36
//!   the rate code;
//! - then 512-byte data blocks `AX`: @4 `deviceFractional` (top bit set: 15-bit fraction of
//!   a second of the timestamp), @14 packed RTC timestamp (YYYYYYMM MMDDDDDh hhhhmmmm
//!   mmssssss, year − 2000), @18 `lightScale` (AAAGGGLLLLLLLLLL: unpacked accel scale
//!   1/2^(8+A) g, gyro range 4000/2^G dps), @24 rate code (3200 / 2^(15 − (c & 15)) Hz),
//!   @25 axes (high nibble 3 or 6; 9 = with magnetometer, not read) and packing (low nibble
//!   2: int16 per axis, AX6 order Gx Gy Gz Ax Ay Az; 0: one u32 per 3-axis sample, three
//!   10-bit signed values and a 2-bit exponent, units 1/256 g), @26 `timestampOffset` (the
//!   sample index at which the timestamp holds), @28 sample count, @30 samples, @510 a
//!   checksum (the 16-bit word sum of the block is 0).
//!
//! Sample k of a block is at `timestamp + fraction + (k − timestampOffset) / rate`; `t` is
//! that minus the first sample's. Accelerometer g → m/s² by the project's g (9.81, the unit
//! `g` of `--acc-unit`), gyroscope dps → rad/s.

use imutraj_core::error::{Error, Result};

/// The samples of a file.
pub struct Cwa {
    pub t: Vec<f64>,
    pub acc: Vec<[f64; 3]>,
    /// AX6 with the gyroscope on.
    pub gyr: Option<Vec<[f64; 3]>>,
    pub rate_hz: f64,
}

fn u16_at(b: &[u8], i: usize) -> u16 {
    u16::from_le_bytes([b[i], b[i + 1]])
}

fn u32_at(b: &[u8], i: usize) -> u32 {
    u32::from_le_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]])
}

/// Seconds since 2000-01-01 of a packed timestamp (civil date → days, Hinnant's algorithm).
fn seconds(ts: u32) -> Option<f64> {
    let y = ((ts >> 26) & 0x3f) as i64 + 2000;
    let mo = ((ts >> 22) & 0x0f) as i64;
    let d = ((ts >> 17) & 0x1f) as i64;
    let (h, mi, s) = (((ts >> 12) & 0x1f) as i64, ((ts >> 6) & 0x3f) as i64, (ts & 0x3f) as i64);
    if !(1..=12).contains(&mo) || !(1..=31).contains(&d) || h > 23 || mi > 59 || s > 59 {
        return None;
    }
    let yy = if mo <= 2 { y - 1 } else { y };
    let era = yy.div_euclid(400);
    let yoe = yy - era * 400;
    let mp = (mo + 9) % 12;
    let doy = (153 * mp + 2) / 5 + d - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    let days = era * 146_097 + doe - 730_425; // 2000-03-01 is day 60 of 2000; 730425 = days to 2000-01-01
    Some((days * 86_400 + h * 3600 + mi * 60 + s) as f64)
}

/// A 10-bit signed field of a packed sample, shifted by the exponent.
fn packed_axis(v: u32, shift: u32, e: u32) -> f64 {
    let raw = ((v >> shift) & 0x3ff) as i32;
    let signed = if raw >= 512 { raw - 1024 } else { raw };
    (signed << e) as f64
}

/// Parse a whole file held in memory.
pub fn parse(name: &str, b: &[u8]) -> Result<Cwa> {
    let bad = |m: String| Error::data_in(name, m);
    if b.len() < 1024 || &b[0..2] != b"MD" {
        return Err(bad("not an Axivity .cwa file (no `MD` header block of 1024 bytes)".into()));
    }
    let sensor_config = b[35];
    let header_gyro_dps = match sensor_config {
        0x00 | 0xff => None,
        c => Some(8000.0 / (1u32 << (c & 0x0f).min(15)) as f64),
    };
    let blocks = (b.len() - 1024) / 512;
    if blocks == 0 {
        return Err(bad("no data blocks after the header".into()));
    }
    let mut out = Cwa { t: Vec::new(), acc: Vec::new(), gyr: None, rate_hz: 0.0 };
    // Whole seconds of the first block, subtracted before adding fractions (precision).
    let mut base = None;
    let mut t0 = None;
    for k in 0..blocks {
        let o = 1024 + 512 * k;
        let blk = &b[o..o + 512];
        if &blk[0..2] != b"AX" {
            // Unwritten sectors (0xff / 0x00) and other block types hold no samples.
            continue;
        }
        let sum = (0..256).fold(0u16, |s, i| s.wrapping_add(u16_at(blk, 2 * i)));
        if sum != 0 {
            return Err(bad(format!(
                "data block {} (byte {o}): checksum mismatch (word sum 0x{sum:04x}, expected 0)",
                k + 1
            )));
        }
        let frac = u16_at(blk, 4);
        let frac_s = if frac & 0x8000 != 0 { (frac & 0x7fff) as f64 / 32768.0 } else { 0.0 };
        let ts = seconds(u32_at(blk, 14)).ok_or_else(|| {
            bad(format!("data block {} (byte {o}): invalid timestamp 0x{:08x}", k + 1, u32_at(blk, 14)))
        })?;
        let ts = ts - *base.get_or_insert(ts);
        let light = u16_at(blk, 18);
        let code = blk[24];
        let rate = 3200.0 / (1u32 << (15 - (code & 0x0f) as u32)) as f64;
        let axes = (blk[25] >> 4) as usize;
        let packing = blk[25] & 0x0f;
        let offset = i16::from_le_bytes([blk[26], blk[27]]) as f64;
        let count = u16_at(blk, 28) as usize;
        if out.rate_hz == 0.0 {
            out.rate_hz = rate;
        }
        let bytes_per = match (axes, packing) {
            (3, 0) => 4,
            (3, 2) => 6,
            (6, 2) => 12,
            (9, 2) => 18,
            _ => {
                return Err(bad(format!(
                    "data block {} (byte {o}): {axes} axes with packing {packing} (expected 3/0, 3/2, 6/2 or 9/2)",
                    k + 1
                )));
            }
        };
        if count * bytes_per > 480 {
            return Err(bad(format!(
                "data block {} (byte {o}): {count} samples do not fit in 480 bytes",
                k + 1
            )));
        }
        let accel_lsb_g =
            if packing == 0 { 1.0 / 256.0 } else { 1.0 / (1u32 << (8 + (light >> 13) as u32)) as f64 };
        let gyro_range = header_gyro_dps.unwrap_or_else(|| 4000.0 / (1u32 << ((light >> 10) & 7)) as f64);
        let gyro_lsb_rad = gyro_range / 32768.0 * std::f64::consts::PI / 180.0;
        let g = imutraj_core::schema::G;
        let d = &blk[30..510];
        for s in 0..count {
            let t = ts + frac_s + (s as f64 - offset) / rate;
            let t0 = *t0.get_or_insert(t);
            out.t.push(t - t0);
            let i16_at = |j: usize| {
                i16::from_le_bytes([d[s * bytes_per + 2 * j], d[s * bytes_per + 2 * j + 1]]) as f64
            };
            let a = if packing == 0 {
                let v = u32_at(d, 4 * s);
                let e = v >> 30;
                [packed_axis(v, 0, e), packed_axis(v, 10, e), packed_axis(v, 20, e)]
            } else if axes == 3 {
                [i16_at(0), i16_at(1), i16_at(2)]
            } else {
                [i16_at(3), i16_at(4), i16_at(5)]
            };
            out.acc.push([a[0] * accel_lsb_g * g, a[1] * accel_lsb_g * g, a[2] * accel_lsb_g * g]);
            if axes >= 6 {
                let w = [i16_at(0) * gyro_lsb_rad, i16_at(1) * gyro_lsb_rad, i16_at(2) * gyro_lsb_rad];
                out.gyr.get_or_insert_with(Vec::new).push(w);
            }
        }
    }
    if out.t.is_empty() {
        return Err(bad("no samples: no `AX` data block with samples".into()));
    }
    if out.gyr.as_ref().is_some_and(|g| g.len() != out.acc.len()) {
        return Err(bad("some data blocks have a gyroscope, others not".into()));
    }
    if let Some(i) = out.t.windows(2).position(|w| w[1] <= w[0]) {
        return Err(bad(format!(
            "sample {}: time does not increase ({} s after {} s)",
            i + 2,
            out.t[i + 1],
            out.t[i]
        )));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fixture(n: &str) -> Vec<u8> {
        std::fs::read(format!("{}/../../testdata/import/axivity/{n}", env!("CARGO_MANIFEST_DIR"))).unwrap()
    }

    #[test]
    fn ax6_unpacked_by_hand() {
        // testdata/import/axivity/PROVENANCE.md: sample i raw [gx,gy,gz,ax,ay,az] =
        // [1000i, −500, 16384 (i = 0) else 0, 0, 2048i − 4096, 4096]; accel 1/4096 g
        // (A = 4), gyro 2000 dps full scale (sensorConfig 2): 2000/32768 dps per count.
        let c = parse("x.cwa", &fixture("ax6_unpacked.cwa")).unwrap();
        assert_eq!(c.rate_hz, 100.0);
        let g = c.gyr.as_ref().unwrap();
        assert_eq!(c.acc.len(), 10);
        let dps = 2000.0 / 32768.0 * std::f64::consts::PI / 180.0;
        for (i, (gi, ai)) in g.iter().zip(&c.acc).enumerate() {
            let fi = i as f64;
            // Two blocks; the second's timestampOffset −5 continues the first at 100 Hz.
            assert!((c.t[i] - fi / 100.0).abs() < 1e-12, "t {i}");
            let ay = (2048.0 * fi - 4096.0) / 4096.0 * 9.81;
            assert_eq!(*ai, [0.0, ay, 9.81]);
            let gz = if i == 0 { 16384.0 * dps } else { 0.0 };
            assert_eq!(*gi, [1000.0 * fi * dps, -500.0 * dps, gz]);
        }
        // 16384 counts of a 2000 dps range: exactly 1000 dps.
        assert!((g[0][2] - 1000f64.to_radians()).abs() < 1e-12);
    }

    #[test]
    fn ax3_packed_by_hand() {
        // (x, y, z, e) = (256,0,0,0), (−256,128,511,0), (100,−512,3,2), (0,0,−1,3), 1/256 g.
        let c = parse("x.cwa", &fixture("ax3_packed.cwa")).unwrap();
        assert!(c.gyr.is_none());
        let g = 9.81 / 256.0;
        let want = [[256.0, 0.0, 0.0], [-256.0, 128.0, 511.0], [400.0, -2048.0, 12.0], [0.0, 0.0, -8.0]];
        for (a, w) in c.acc.iter().zip(want) {
            assert_eq!(*a, [w[0] * g, w[1] * g, w[2] * g]);
        }
        assert_eq!(c.t, [0.0, 0.02, 0.04, 0.06]);
    }

    #[test]
    fn corrupted_block_is_named() {
        let mut b = fixture("ax6_unpacked.cwa");
        b[1024 + 512 + 40] ^= 1;
        let e = parse("x.cwa", &b).err().unwrap().to_string();
        assert!(e.contains("data block 2 (byte 1536): checksum mismatch"), "{e}");
        assert!(parse("x.cwa", b"MD").is_err());
    }

    #[test]
    fn known_timestamp() {
        // 2000-01-01 00:00:00 is 0; 2024-05-01 12:00:00 is 8887 days + 12 h later.
        assert_eq!(seconds((1 << 22) | (1 << 17)), Some(0.0));
        let ts = (24 << 26) | (5 << 22) | (1 << 17) | (12 << 12);
        assert_eq!(seconds(ts), Some(8887.0 * 86400.0 + 43200.0));
    }

    #[test]
    fn mutations_never_panic() {
        let b = fixture("ax6_unpacked.cwa");
        crate::for_each_mutation(&b, 0x2545_f491_4f6c_dd1du64, 3000, |m| {
            let _ = parse("x.cwa", m);
        });
    }
}
