//! JSON number text to `f64` with the bits `str::parse::<f64>` gives, faster on the short
//! numbers most of a stream is made of (times, sensor samples, marker coordinates): every
//! tool reads several per record.
//!
//! Tokens of at most [`SHORT`] bytes take Clinger's fast path below; longer ones (the
//! 17-digit round-trip output of a tool, huge exponents) go straight to `str::parse`, whose
//! Eisel–Lemire path is the fast one for them (measured: the fast path first only adds
//! work there).

const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16, 1e17, 1e18,
    1e19, 1e20, 1e21, 1e22,
];

/// Advance over a number in JSON syntax, `-?(0|[1-9][0-9]*)(\.[0-9]+)?([eE][+-]?[0-9]+)?`,
/// and return its value (finite, else `None`), correctly rounded like `str::parse::<f64>`:
/// when the decimal digits form an integer `m ≤ 2⁵³` and the power of ten `|e| ≤ 22`, both
/// `m` and `10^e` are exact doubles and one IEEE multiplication or division rounds the
/// exact value once (Clinger's fast path, the first step of Rust's own `dec2flt`); any
/// other number goes through `str::parse`.
pub fn json_number(s: &[u8], i: &mut usize) -> Option<f64> {
    let start = *i;
    let mut p = start;
    let mut m: u64 = 0;
    let mut nd = 0usize; // digits in m (a leading 0 adds nothing); more than 19 = slow path
    let neg = s.get(p) == Some(&b'-');
    p += usize::from(neg);
    match s.get(p) {
        Some(b'0') => p += 1,
        Some(b'1'..=b'9') => {
            digits_into(s, &mut p, &mut m, &mut nd);
        }
        _ => return None,
    }
    let mut frac = 0i64;
    if s.get(p) == Some(&b'.') {
        p += 1;
        let p0 = p;
        frac = digits_into(s, &mut p, &mut m, &mut nd) as i64;
        if p == p0 {
            return None;
        }
    }
    let mut exp = 0i64;
    if matches!(s.get(p), Some(b'e' | b'E')) {
        p += 1;
        let eneg = s.get(p) == Some(&b'-');
        if matches!(s.get(p), Some(b'+' | b'-')) {
            p += 1;
        }
        let p0 = p;
        while let Some(&c) = s.get(p) {
            let d = c.wrapping_sub(b'0');
            if d > 9 {
                break;
            }
            exp = (exp * 10 + i64::from(d)).min(1 << 40);
            p += 1;
        }
        if p == p0 {
            return None;
        }
        if eneg {
            exp = -exp;
        }
    }
    *i = p;
    let e10 = exp - frac;
    let v = if nd <= 19 && m <= 1 << 53 && (-22..=22).contains(&e10) {
        let x = m as f64;
        let x = if e10 >= 0 { x * POW10[e10 as usize] } else { x / POW10[(-e10) as usize] };
        if neg { -x } else { x }
    } else {
        std::str::from_utf8(s.get(start..p)?).ok()?.parse::<f64>().ok()?
    };
    v.is_finite().then_some(v)
}

/// Digits from `s[*p..]` into `m` while it holds fewer than 19 (`nd` counts them all);
/// returns how many went into `m`.
#[inline(always)]
fn digits_into(s: &[u8], p: &mut usize, m: &mut u64, nd: &mut usize) -> usize {
    let mut taken = 0;
    while let Some(&c) = s.get(*p) {
        let d = c.wrapping_sub(b'0');
        if d > 9 {
            break;
        }
        if *nd < 19 {
            *m = *m * 10 + u64::from(d);
            taken += 1;
        }
        *nd += 1;
        *p += 1;
    }
    taken
}

/// Longest token [`parse`] tries on the fast path first: 16 bytes hold at most 16 digits,
/// so most such tokens have `m ≤ 2⁵³`.
pub const SHORT: usize = 16;

/// A whole text that is one JSON number, as a finite `f64` (`None` otherwise).
pub fn parse(text: &str) -> Option<f64> {
    if text.len() <= SHORT {
        let mut i = 0;
        return json_number(text.as_bytes(), &mut i).filter(|_| i == text.len());
    }
    match text.as_bytes().first() {
        Some(b'-' | b'0'..=b'9') => text.parse::<f64>().ok().filter(|x| x.is_finite()),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_have_the_bits_of_str_parse() {
        let mut cases: Vec<String> = [
            "0",
            "-0",
            "0.0",
            "-0.0",
            "1",
            "-1",
            "0.1",
            "0.2635933",
            "-0.00785",
            "9007199254740992",
            "9007199254740993",
            "9007199254740993.0",
            "123456789012345678901234",
            "1e22",
            "1e23",
            "1.5e-22",
            "4.9e-324",
            "2.2250738585072014e-308",
            "1.7976931348623157e308",
            "0.30000000000000004",
            "123.456e-5",
            "1E+2",
            "1e-0",
            "0.0000000000000000000000001",
            "12345678901234567890",
            "1234567890123456789",
            "0.1234567890123456789012",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        let mut seed = 7u64;
        for _ in 0..20000 {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            let digits = 1 + (seed >> 60) as usize;
            let int = (seed >> 8) % 10u64.pow(digits.min(12) as u32);
            let point = (seed >> 33) % (digits as u64 + 2);
            let e = ((seed >> 40) % 61) as i64 - 30;
            let mut t = int.to_string();
            if point > 0 && (point as usize) < t.len() {
                t.insert(t.len() - point as usize, '.');
            }
            if seed & 1 == 1 {
                t.push_str(&format!("e{e}"));
            }
            if seed & 2 == 2 {
                t.insert(0, '-');
            }
            cases.push(t);
        }
        for c in &cases {
            let mut i = 0;
            let got = json_number(c.as_bytes(), &mut i);
            let want = c.parse::<f64>().ok().filter(|x| x.is_finite());
            assert_eq!(got.map(f64::to_bits), want.map(f64::to_bits), "{c}");
            assert_eq!(i, c.len(), "{c}");
        }
        for bad in ["", "-", "01x", ".5", "1.", "1e", "1e+", "+1", "1e999"] {
            let mut i = 0;
            let r = json_number(bad.as_bytes(), &mut i);
            assert!(r.is_none() || i < bad.len(), "{bad}");
        }
    }

    #[test]
    fn whole_texts_short_and_long() {
        for (s, want) in [
            ("8.686957", Some(8.686957)),
            ("-0.23983190664322135", Some(-0.23983190664322135)),
            ("1e400", None),
            ("1.5 ", None),
            ("", None),
            ("x", None),
            ("0.1234567890123456789", Some(0.123_456_789_012_345_68)),
        ] {
            assert_eq!(parse(s).map(f64::to_bits), want.map(f64::to_bits), "{s}");
        }
    }
}
