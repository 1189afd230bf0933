//! Vendor presets against their fixtures (`testdata/import/<format>/`, PROVENANCE.md there):
//! every expected number is the file's value converted by hand (deg → rad as π/180, g as
//! 9.81, Xsens a.u. × 40 µT, local_flux = gauss × 100 µT, ms / 1000, µs / 10^6).

use super::*;
use crate::imu_csv::{ImuCsv, Layout, Sample};
use std::f64::consts::PI;

fn read_with(text: &str, layout: Layout, o: &CsvOptions) -> Result<(Vec<Sample>, Vec<String>)> {
    let mut r = ImuCsv::new(Lines::new(text.as_bytes(), "f.csv"), layout, o)?;
    let mut v = Vec::new();
    while let Some(s) = r.next_sample()? {
        v.push(s);
    }
    Ok((v, r.take_warnings()))
}

fn read(text: &str, v: Vendor) -> (Vec<Sample>, Vec<String>) {
    read_with(text, Layout::Vendor(v), &CsvOptions::default()).unwrap()
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

const MT: &str = include_str!("../../../../testdata/import/xsens/MT_012005D6_031-000_00B421AF_head.txt");
const DOT: &str = include_str!("../../../../testdata/import/xsens-dot/xsens_dot_constructed.csv");
const SHIMMER: &str = include_str!("../../../../testdata/import/shimmer/devicely_read_test_data_head.csv");
const SHIMMER_TAB: &str = include_str!("../../../../testdata/import/shimmer/consensys_tab_constructed.csv");
const BT: &str = include_str!("../../../../testdata/import/blue-trident/capture_u_constructed.csv");
const NEXUS: &str = include_str!("../../../../testdata/import/nexus-devices/nexus_devices_constructed.csv");
const GENERIC: &str = include_str!("../../../../testdata/import/generic/gyro_only_decimal_comma.csv");

#[test]
fn xsens_mt_manager_opensim_sample() {
    assert_eq!(sniff(MT.as_bytes()), Some(Ok(Vendor::Xsens)));
    let (v, w) = read(MT, Vendor::Xsens);
    assert!(w.is_empty(), "{w:?}");
    assert_eq!(v.len(), 6);
    // SampleTimeFine is empty in this export: PacketCounter 03583.. at `// Update Rate: 100.0Hz`.
    assert_eq!(v[5].t, 0.05);
    assert_eq!(v[0].acc, Some([3.030769, 5.254238, -7.714005])); // m/s² as written
    assert_eq!(v[0].gyr, [0.005991, -0.032133, 0.022713]); // rad/s as written
    let m = v[0].mag.unwrap();
    for (a, b) in m.iter().zip([-0.045410 * 40.0, -0.266113 * 40.0, 0.897217 * 40.0]) {
        assert!(close(*a, b, 1e-12), "{a} {b}");
    }
    assert_eq!(v[5].line, 12);
}

#[test]
fn xsens_dot_wrap_and_gap() {
    assert!(matches!(sniff(DOT.as_bytes()), Some(Err(m)) if m.contains("--format xsens-dot")));
    let (v, w) = read(DOT, Vendor::XsensDot);
    // SampleTimeFine 4294950000, 4294966667, then wrapped 16038 (= 4294983334 − 2^32), ….
    let want = [0.0, 0.016667, 0.033334, 0.083335, 0.100002];
    for (s, t) in v.iter().zip(want) {
        assert!(close(s.t, t, 1e-12), "{} {t}", s.t);
    }
    assert_eq!(v.len(), 5, "the gap is kept, nothing is invented");
    assert_eq!(v[0].gyr, [PI / 4.0, -PI / 2.0, PI]); // 45, -90, 180 deg/s
    assert_eq!(v[0].mag, Some([20.0, -10.0, 40.0])); // 0.5, -0.25, 1 a.u. × 40 µT
    assert_eq!(w.len(), 1);
    assert!(w[0].starts_with("f.csv:5: warning: PacketCounter jumps to 105: 2 samples missing"), "{}", w[0]);
}

#[test]
fn xsens_packet_counter_wraps_at_16_bits() {
    let text = "// Update Rate: 100.0Hz\nPacketCounter\tSampleTimeFine\tAcc_X\tAcc_Y\tAcc_Z\tGyr_X\tGyr_Y\tGyr_Z\n\
                65534\t\t0\t0\t9.8\t0\t0\t0\n65535\t\t0\t0\t9.8\t0\t0\t0\n00000\t\t0\t0\t9.8\t0\t0\t0\n00002\t\t0\t0\t9.8\t0\t0\t0\n";
    let (v, w) = read(text, Vendor::Xsens);
    let t: Vec<f64> = v.iter().map(|s| s.t).collect();
    assert_eq!(t, [0.0, 0.01, 0.02, 0.04]);
    assert_eq!(w.len(), 1, "{w:?}");
    assert!(w[0].contains("1 samples missing"));
}

#[test]
fn shimmer_devicely_sample() {
    assert_eq!(sniff(SHIMMER.as_bytes()), Some(Ok(Vendor::Shimmer)));
    let (v, _) = read(SHIMMER, Vendor::Shimmer);
    let t: Vec<f64> = v.iter().map(|s| s.t).collect();
    assert_eq!(t, [0.0, 0.023, 0.04, 0.065, 0.077]); // Timestamp_Unix_CAL in ms
    // Low-noise accelerometer, not the wide-range one (−3.93…).
    assert_eq!(v[0].acc, Some([-1.434782608695652, 10.0, 0.5543478260869565]));
    let g = v[0].gyr;
    assert!(close(g[0], 0.13740458015267176 * PI / 180.0, 1e-15));
    assert!(close(g[2], -0.183206106870229 * PI / 180.0, 1e-15));
    let m = v[0].mag.unwrap();
    assert!(close(m[1], -0.9160419790104948 * 100.0, 1e-12)); // local_flux = gauss
}

#[test]
fn shimmer_tab_calibrated_columns_chosen() {
    assert_eq!(sniff(SHIMMER_TAB.as_bytes()), Some(Ok(Vendor::Shimmer)));
    let (v, _) = read(SHIMMER_TAB, Vendor::Shimmer);
    assert_eq!(v.len(), 3);
    assert_eq!(v[0].acc, Some([0.25, -0.5, 9.75])); // Accel_LN, not Accel_WR's 9.0
    assert_eq!(v[0].gyr, [PI / 2.0, -PI / 4.0, 0.0]); // Gyro_*_CAL, not _RAW's 1200
    assert_eq!(v[2].t, 0.01953125); // mSecs: 19.53125 ms
}

#[test]
fn shimmer_raw_only_is_refused() {
    let text = "\"sep=,\"\nS_Timestamp_CAL,S_Accel_LN_X_CAL,S_Accel_LN_Y_CAL,S_Accel_LN_Z_CAL,S_Gyro_X_RAW,S_Gyro_Y_RAW,S_Gyro_Z_RAW\nmSecs,m/(s^2),m/(s^2),m/(s^2),no_units,no_units,no_units\n1,0,0,9.8,1,2,3\n";
    let e = read_with(text, Layout::Vendor(Vendor::Shimmer), &CsvOptions::default()).err().unwrap();
    assert!(e.to_string().starts_with("f.csv:2: only uncalibrated gyro columns (`S_Gyro_X_RAW`)"), "{e}");
}

#[test]
fn units_row_unknown_unit_names_column_and_known_units() {
    let text = SHIMMER_TAB.replace("\tdeg/s\tdeg/s\tdeg/s\t\n", "\trpm\tdeg/s\tdeg/s\t\n");
    let e = read_with(&text, Layout::Vendor(Vendor::Shimmer), &CsvOptions::default()).err().unwrap();
    assert_eq!(
        e.to_string(),
        format!("f.csv:3: column 11 (`gyr_x`): unknown gyroscope unit `rpm` (known: {})", Unit::GYR_KNOWN)
    );
}

#[test]
fn blue_trident_units_from_names() {
    assert_eq!(sniff(BT.as_bytes()), Some(Ok(Vendor::BlueTrident)));
    let (v, _) = read(BT, Vendor::BlueTrident);
    assert_eq!(v.len(), 4);
    assert_eq!(v[3].t, 0.0048);
    assert_eq!(v[3].gyr, [0.0, 0.0, 2.0 * PI]); // 360 deg/s
    assert_eq!(v[0].acc, Some([0.25, -9.75, 0.5]));
    let bad = BT.replace("gx_deg/s", "gx_rpm");
    let e = read_with(&bad, Layout::Vendor(Vendor::BlueTrident), &CsvOptions::default()).err().unwrap();
    assert!(e.to_string().starts_with("f.csv:1: column `gx_rpm`: unknown gyroscope unit `rpm`"), "{e}");
}

#[test]
fn nexus_devices_block() {
    assert_eq!(sniff(NEXUS.as_bytes()), Some(Ok(Vendor::NexusDevices)));
    let (v, _) = read(NEXUS, Vendor::NexusDevices);
    assert_eq!(v.len(), 4, "the block ends at the blank line before Trajectories");
    assert_eq!(v[0].acc, Some([0.0, 0.0, 9.81])); // 1 g
    assert_eq!(v[3].acc, Some([0.0, 0.0, 19.62]));
    assert_eq!(v[1].gyr, [PI, -PI / 2.0, 0.0]);
    assert_eq!(v[0].mag, Some([20.0, 0.0, -40.0]), "MAGX, not the force plate's moment Mx");
    assert_eq!(v[3].t, 0.015); // 3 samples at 200 Hz
}

#[test]
fn nexus_devices_axes_under_output_names_and_several_imus() {
    let text = "Devices\n100\n,,A - Accelerometer,,,A - Gyroscope,,,B - Accelerometer,,,B - Gyroscope,,\n\
                Frame,Sub Frame,X,Y,Z,X,Y,Z,X,Y,Z,X,Y,Z\n,,m/s^2,m/s^2,m/s^2,rad/s,rad/s,rad/s,m/s^2,m/s^2,m/s^2,rad/s,rad/s,rad/s\n\
                1,0,1,2,3,4,5,6,7,8,9,10,11,12\n";
    let e = read_with(text, Layout::Vendor(Vendor::NexusDevices), &CsvOptions::default()).err().unwrap();
    assert_eq!(e.to_string(), "f.csv: the Devices block holds several IMUs: choose one with --sensor (A, B)");
    let o = CsvOptions { sensor: Some("B".into()), ..Default::default() };
    let (v, _) = read_with(text, Layout::Vendor(Vendor::NexusDevices), &o).unwrap();
    assert_eq!(v[0].acc, Some([7.0, 8.0, 9.0]));
    assert_eq!(v[0].gyr, [10.0, 11.0, 12.0]);
}

#[test]
fn generic_gyro_only_decimal_comma_ticks() {
    let o = CsvOptions {
        comment: Some("#".into()),
        decimal_comma: true,
        units_row: Some(4),
        time: Some("tick".into()),
        time_div: 12800.0,
        gyro_only: true,
        ..Default::default()
    };
    let (v, _) = read_with(GENERIC, Layout::Generic, &o).unwrap();
    assert_eq!(v.len(), 3);
    assert_eq!(v[0].acc, None);
    let d = PI / 180.0;
    assert_eq!(v[0].gyr, [0.5 * d, -1.25 * d, 90.0 * d]);
    assert_eq!(v[1].t, 0.01); // 128 ticks at 12800 Hz
    assert_eq!(v[2].line, 7);
}

#[test]
fn generic_option_errors() {
    let no_acc = "t,gx,gy,gz\n0,1,2,3\n";
    let e = read_with(no_acc, Layout::Generic, &CsvOptions::default()).err().unwrap();
    assert!(e.to_string().contains("pass --gyro-only"), "{e}");
    let o = CsvOptions { decimal_comma: true, ..Default::default() };
    let e = read_with("t,ax,ay,az,gx,gy,gz\n", Layout::Generic, &o).err().unwrap();
    assert!(e.to_string().contains("--decimal-comma needs a delimiter other than `,`"), "{e}");
    // Semicolons guessed, decimal comma, skipped preamble lines.
    let o = CsvOptions { decimal_comma: true, skip_rows: 2, ..Default::default() };
    let (v, _) = read_with(
        "junk\nmore junk\nt;ax;ay;az;gx;gy;gz\n0;1,5;0;0;0;0;0\n0,01;0;0;0;0;0;0\n",
        Layout::Generic,
        &o,
    )
    .unwrap();
    assert_eq!(v[0].acc, Some([1.5, 0.0, 0.0]));
    assert_eq!(v[1].t, 0.01);
    let o = CsvOptions { header_row: Some(3), ..Default::default() };
    let (v, _) =
        read_with("junk\n# x\nt\tax\tay\taz\tgx\tgy\tgz\n0\t1\t2\t3\t4\t5\t6\n", Layout::Generic, &o)
            .unwrap();
    assert_eq!(v[0].gyr, [4.0, 5.0, 6.0]);
}

#[test]
fn time_units_and_separators() {
    assert_eq!(sep_line("\"sep=\t\""), Some('\t'));
    assert_eq!(sep_line("sep=;"), Some(';'));
    assert_eq!(sep_line("t,ax"), None);
    assert_eq!(Unit::parse_time("mSecs"), Some(1e3));
    assert_eq!(Unit::parse_acc("m/(s^2)"), Some(Unit::Scale(1.0)));
    assert_eq!(Unit::parse_acc("mm/s^2"), Some(Unit::Scale(1e-3)));
    assert_eq!(Unit::parse_mag("local_flux"), Some(Unit::Scale(100.0)));
    assert_eq!(rate_from_comments(&["// Update Rate: 60.0Hz".into()]), Some(60.0));
}

#[test]
fn shimmer_repeated_host_timestamp_is_refused_with_the_way_out() {
    // The full devicely file repeats 1.595933810157E12 on its rows 6 and 7.
    let last = SHIMMER.lines().last().unwrap();
    let text = format!("{SHIMMER}{last}\n");
    let e = read_with(&text, Layout::Vendor(Vendor::Shimmer), &CsvOptions::default()).err().unwrap();
    assert!(e.to_string().starts_with("f.csv:9: time t = 0.077 s repeats"), "{e}");
    assert!(e.to_string().contains("pass --rate HZ"), "{e}");
    let o = CsvOptions { rate: Some(51.2), ..Default::default() };
    let (v, _) = read_with(&text, Layout::Vendor(Vendor::Shimmer), &o).unwrap();
    assert_eq!(v[5].t, 5.0 / 51.2);
}

const MT22_COMMA: &str =
    include_str!("../../../../testdata/import/xsens/MT2022_ACC_GYRO_ROT_MAT_COMMA_00B42D4B.txt");
const MT22_SEMI: &str =
    include_str!("../../../../testdata/import/xsens/MT2022_ACC_GYRO_ROT_MAT_SEMICOLON_00B42D4B.txt");
const MT22_NAN: &str =
    include_str!("../../../../testdata/import/xsens/MT2022_ACC_GYRO_ROT_ALL_TAB_NAN_00B42D4B.txt");

#[test]
fn xsens_mt_manager_2022_delimiters_and_nan() {
    let x = Layout::Vendor(Vendor::Xsens);
    for text in [MT22_COMMA, MT22_SEMI, MT22_NAN] {
        assert_eq!(sniff(text.as_bytes()), Some(Ok(Vendor::Xsens)));
        // No `Update Rate` comment in MT Manager 2022 and SampleTimeFine NaN or empty.
        let e = read_with(text, x, &CsvOptions::default()).err().unwrap();
        assert!(e.to_string().starts_with("f.csv:14: SampleTimeFine is empty (or NaN)"), "{e}");
    }
    let o = CsvOptions { rate: Some(100.0), ..Default::default() };
    let (a, _) = read_with(MT22_COMMA, x, &o).unwrap();
    let (b, _) = read_with(MT22_SEMI, x, &o).unwrap();
    assert_eq!(a, b, "the same recording with `,` and `;`");
    assert_eq!(a.len(), 5);
    assert_eq!(a[0].acc, Some([0.074225, -0.040975, 9.922524]));
    assert_eq!(a[4].gyr, [0.002574, 0.006178, -0.001358]);
    assert_eq!(a[4].t, 0.04);
    assert_eq!(a[0].mag, None);
    // The NaN file has Acc_X = NaN in its first row: refused, not imported as a number.
    let e = read_with(MT22_NAN, x, &o).err().unwrap();
    assert_eq!(e.to_string(), "f.csv:14: acc_x is not finite (`NaN`)");
}

const DOT_LOGGER: &str =
    include_str!("../../../../testdata/import/xsens-dot/xsens_dot_logger_constructed.csv");

#[test]
fn xsens_dot_logger_preamble_is_detected_and_skipped() {
    assert_eq!(sniff(DOT_LOGGER.as_bytes()), Some(Ok(Vendor::XsensDot)));
    let (a, wa) = read(DOT_LOGGER, Vendor::XsensDot);
    let (b, _) = read(DOT, Vendor::XsensDot);
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(&b) {
        assert_eq!((x.t, x.acc, x.gyr, x.mag), (y.t, y.acc, y.gyr, y.mag));
        assert_eq!(x.line, y.line + 11, "11 preamble lines");
    }
    assert!(wa[0].starts_with("f.csv:16: warning: PacketCounter jumps to 105"), "{wa:?}");
    assert_eq!(rate_from_comments(&["OutputRate:,60Hz,,,,".into()]), Some(60.0));
    let no_header = "sep=,\nDeviceTag:,Wrist,,\nOutputRate:,60Hz,,\n";
    let e = read_with(no_header, Layout::Vendor(Vendor::XsensDot), &CsvOptions::default()).err().unwrap();
    assert_eq!(e.to_string(), "f.csv: no header row starting with `PacketCounter`");
}

/// Every fixture cut at every byte and with bytes replaced by delimiters, line ends, letters
/// or invalid UTF-8, read with every vendor layout: errors, never a panic.
#[test]
fn mutated_fixtures_never_panic() {
    let all = [MT, MT22_COMMA, MT22_NAN, DOT, DOT_LOGGER, SHIMMER, SHIMMER_TAB, BT, NEXUS];
    let layouts =
        [Vendor::Xsens, Vendor::XsensDot, Vendor::Shimmer, Vendor::BlueTrident, Vendor::NexusDevices];
    let opts = [
        CsvOptions::default(),
        CsvOptions { rate: Some(100.0), gyro_only: true, ..Default::default() },
        CsvOptions {
            decimal_comma: true,
            delimiter: Some(';'),
            sensor: Some("IMU1".into()),
            ..Default::default()
        },
    ];
    let mut runs = 0usize;
    for text in all {
        let b = text.as_bytes();
        let step = (b.len() / 97).max(1);
        for i in (0..b.len()).step_by(step) {
            let mut variants: Vec<Vec<u8>> = vec![b[..i].to_vec()];
            for c in [b'\t', b',', b';', b'\n', b'x', b'-', 0xff] {
                let mut m = b.to_vec();
                m[i] = c;
                variants.push(m);
            }
            for m in &variants {
                for v in layouts {
                    for o in &opts {
                        if let Ok(mut r) = ImuCsv::new(Lines::new(&m[..], "m.csv"), Layout::Vendor(v), o) {
                            while let Ok(Some(_)) = r.next_sample() {}
                        }
                        runs += 1;
                    }
                }
            }
        }
    }
    assert_eq!(runs, 111_480);
}
