//! Tests of the IMU CSV reader: layouts, units, column maps, regions, errors.

use super::*;

fn read(text: &str, layout: Layout, o: &CsvOptions) -> Result<Vec<Sample>> {
    let mut r = ImuCsv::new(Lines::new(text.as_bytes(), "i.csv"), layout, o)?;
    let mut v = Vec::new();
    while let Some(s) = r.next_sample()? {
        v.push(s);
    }
    Ok(v)
}

#[test]
fn header_names_are_recognised() {
    let h: Vec<String> =
        ["Time", "AccX", "AccY", "AccZ", "gyro_x", "gyro_y", "gyro_z", "mx", "my", "mz", "temp"]
            .iter()
            .map(|s| s.to_string())
            .collect();
    let m = auto_map(&h, true).unwrap();
    assert_eq!(
        m,
        ColumnMap {
            t: Some(0),
            index: None,
            counter: None,
            acc: Some([1, 2, 3]),
            gyr: [4, 5, 6],
            mag: Some([7, 8, 9]),
            pose: None
        }
    );
}

#[test]
fn units_and_time() {
    let o = CsvOptions {
        acc: Some(Unit::acc("g").unwrap()),
        gyr: Some(Unit::gyr("dps").unwrap()),
        mag: Some(Unit::mag("gauss").unwrap()),
        time_div: 1000.0,
        ..Default::default()
    };
    let v = read(
        "t,ax,ay,az,gx,gy,gz,mx,my,mz\n1000,0,0,1,180,0,0,0.5,0,0\n1010,0,0,1,0,0,0,0,0,0\n",
        Layout::Generic,
        &o,
    )
    .unwrap();
    assert_eq!(v[0].acc, Some([0.0, 0.0, 9.81]));
    assert!((v[0].gyr[0] - std::f64::consts::PI).abs() < 1e-15);
    assert_eq!(v[0].mag, Some([50.0, 0.0, 0.0]));
    assert_eq!(v[0].t, 0.0);
    assert_eq!(v[1].t, 0.01);
}

#[test]
fn positional_columns_without_header() {
    let o = CsvOptions {
        columns: Some("_,acc_x,acc_y,acc_z,gyr_x,gyr_y,gyr_z".into()),
        rate: Some(100.0),
        ..Default::default()
    };
    let v = read("9,1,2,3,4,5,6\n9,1,2,3,4,5,6\n", Layout::Generic, &o).unwrap();
    assert_eq!(v.len(), 2);
    assert_eq!(v[1].t, 0.01);
    assert_eq!(v[1].acc, Some([1.0, 2.0, 3.0]));
}

#[test]
fn errors_name_line_and_cause() {
    let o = CsvOptions { rate: Some(10.0), ..Default::default() };
    let e = |t: &str, o: &CsvOptions| read(t, Layout::Generic, o).unwrap_err().to_string();
    assert_eq!(e("ax,ay,az,gx,gy,gz\n1,2,3,4,5,6\n1,2,,4,5,6\n", &o), "i.csv:3: acc_z is empty (column 3)");
    assert_eq!(e("ax,ay,az,gx,gy,gz\n1,2,3,4,5,nan\n", &o), "i.csv:2: gyr_z is not finite (`nan`)");
    assert_eq!(e("ax,ay,az,gx,gy,gz\n1,2,3e,4,5,6\n", &o), "i.csv:2: acc_z: `3e` is not a number");
    assert_eq!(
        e("ax,ay,az,gx,gy\n", &o),
        "i.csv:1: header: `gyr` needs all three of gyr_x, gyr_y, gyr_z; name the columns with --columns"
    );
    assert_eq!(
        e("t,ax,ay,az,gx,gy,gz\n1,1,2,3,4,5,6\n1,1,2,3,4,5,6\n", &CsvOptions::default()),
        "i.csv:3: time t = 0 s repeats the previous sample's 0 s"
    );
    assert_eq!(
        e("ax,ay,az,gx,gy,gz\n2000,0,0,0,0,0\n", &o),
        "i.csv:2: |acc| = 2000 in the first sample: these look like raw counts, not m/s²; pass --acc-unit counts (or g, m/s2) and --gyr-unit"
    );
    let no_rate = ImuCsv::new(
        Lines::new(&b"ax,ay,az,gx,gy,gz\n"[..], "i.csv"),
        Layout::Generic,
        &CsvOptions::default(),
    );
    assert_eq!(
        no_rate.err().unwrap().to_string(),
        "i.csv: the file has no time column: pass --rate HZ or --time NAME"
    );
}

#[test]
fn regions_label_rows() {
    let j: serde_json::Value =
        serde_json::from_str(r#"{"x_p":{"start":1,"end":2},"z_rot":{"start":2,"end":3}}"#).unwrap();
    let o = CsvOptions {
        rate: Some(1.0),
        regions: Some(Regions::from_json("r.json", &j).unwrap()),
        ..Default::default()
    };
    let v =
        read("ax,ay,az,gx,gy,gz\n0,0,0,0,0,0\n0,0,0,0,0,0\n0,0,0,0,0,0\n0,0,0,0,0,0\n", Layout::Generic, &o)
            .unwrap();
    let poses: Vec<_> = v.iter().map(|s| s.pose).collect();
    assert_eq!(poses, [None, Some("x+"), Some("rot_z"), None]);
    let bad: serde_json::Value =
        serde_json::from_str(r#"{"x_p":{"start":1,"end":5},"x_a":{"start":3,"end":6}}"#).unwrap();
    assert_eq!(
        Regions::from_json("r.json", &bad).unwrap_err().to_string(),
        "r.json: regions `x+` and `x-` overlap"
    );
}

#[test]
fn imucal_parts_sorted_by_sample_index() {
    let text = "part,samples,acc_x,acc_y,acc_z,gyr_x,gyr_y,gyr_z\nx_a,2,1,0,0,0,0,0\nx_a,3,1,0,0,0,0,0\nx_p,0,2,0,0,0,0,0\nx_p,1,2,0,0,0,0,0\n";
    let o = CsvOptions {
        rate: Some(2.0),
        acc: Some(Unit::Counts),
        gyr: Some(Unit::Counts),
        ..Default::default()
    };
    let mut r = ImuCsv::new(Lines::new(text.as_bytes(), "a.csv"), Layout::Imucal, &o).unwrap();
    let v = r.read_sorted().unwrap();
    let got: Vec<(f64, Option<&str>)> = v.iter().map(|s| (s.t, s.pose)).collect();
    assert_eq!(got, [(0.0, Some("x+")), (0.5, Some("x+")), (1.0, Some("x-")), (1.5, Some("x-"))]);
}

#[test]
fn gaitmap_needs_a_sensor_choice() {
    let text = "sensor,left_sensor,right_sensor,left_sensor,right_sensor,left_sensor,right_sensor,left_sensor,right_sensor,left_sensor,right_sensor,left_sensor,right_sensor\naxis,acc_x,acc_x,acc_y,acc_y,acc_z,acc_z,gyr_x,gyr_x,gyr_y,gyr_y,gyr_z,gyr_z\n0,1,2,3,4,5,6,180,360,0,0,0,0\n";
    let o = CsvOptions { rate: Some(204.8), ..Default::default() };
    let e = ImuCsv::new(Lines::new(text.as_bytes(), "g.csv"), Layout::Gaitmap, &o).err().unwrap();
    assert_eq!(
        e.to_string(),
        "g.csv: the file holds several sensors: choose one with --sensor (left_sensor, right_sensor)"
    );
    let o = CsvOptions { sensor: Some("right_sensor".into()), ..o };
    let v = read(text, Layout::Gaitmap, &o).unwrap();
    assert_eq!(v[0].acc, Some([2.0, 4.0, 6.0]));
    assert!((v[0].gyr[0] - 2.0 * std::f64::consts::PI).abs() < 1e-15);
}

#[test]
fn files_cut_short_are_refused() {
    let o = CsvOptions { rate: Some(10.0), ..Default::default() };
    let e = |t: &str, l: Layout| read(t, l, &o).unwrap_err().to_string();
    let h = "ax,ay,az,gx,gy,gz\n";
    // Cut inside the last number: `5.2` of `5.25` parses, only the newline is missing.
    assert_eq!(
        e(&format!("{h}1,2,3,4,5,6\n1,2,3,4,5,5.2"), Layout::Generic),
        "i.csv:3: the file ends inside this row (no newline after it): cut short?"
    );
    assert_eq!(
        e(&format!("{h}1,2,3,4,5,6\n1,2,3\n"), Layout::Generic),
        "i.csv:3: row has 3 cells, the header has 6 columns"
    );
    assert_eq!(e(h, Layout::Generic), "i.csv:2: no data rows after the header");
    let g = "sensor,s,s,s,s,s,s\naxis,acc_x,acc_y,acc_z,gyr_x,gyr_y,gyr_z\n";
    assert_eq!(e(g, Layout::Gaitmap), "i.csv:3: no data rows after the header");
    assert_eq!(
        e(&format!("{g}0,1,2,3,4,5,6\n1,1,2,3,4,5,6"), Layout::Gaitmap),
        "i.csv:4: the file ends inside this row (no newline after it): cut short?"
    );
    assert_eq!(
        e(&format!("{g}0,1,2,3,4,5\n"), Layout::Gaitmap),
        "i.csv:3: row has 6 cells, the header has 7 columns"
    );
    // Headerless rows: a cut last row is refused too.
    let p = CsvOptions { columns: Some("acc_x,acc_y,acc_z,gyr_x,gyr_y,gyr_z".into()), ..o.clone() };
    let cut = read("1,2,3,4,5,6\n1,2,3,4,5,6", Layout::Generic, &p).unwrap_err().to_string();
    assert_eq!(cut, "i.csv:2: the file ends inside this row (no newline after it): cut short?");
    assert_eq!(read(&format!("{h}1,2,3,4,5,6\n\n"), Layout::Generic, &o).unwrap().len(), 1);
}
