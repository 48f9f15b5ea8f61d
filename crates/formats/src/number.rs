//! Numbers in text: formatting for the writers — the shortest decimal that reads back to the
//! same f64 (the Żmij algorithm, crate `zmij`), without an allocation per value — and
//! [`parse_f64`] for the readers, `str::parse::<f64>` with a fast path for the plain decimals
//! of motion-capture tables.

/// Appends `v` to `s`: the shortest representation that parses back to the same value
/// (`-0` as `0`, integral values below 10¹⁵ without a fractional part, otherwise the
/// shortest form, e.g. `0.0125`, `1.5e-7`); NaN as nothing (an empty field), ±∞ as
/// `inf` / `-inf`.
#[inline]
pub fn push_number(s: &mut String, v: f64) {
    if v.is_nan() {
        return;
    }
    if v.is_infinite() {
        s.push_str(if v > 0.0 { "inf" } else { "-inf" });
        return;
    }
    if v == 0.0 {
        s.push('0');
        return;
    }
    // integral (a cast and a comparison: `fract` is a libm call on baseline x86-64)
    if v.abs() < 1e15 && (v as i64) as f64 == v {
        s.push_str(itoa::Buffer::new().format(v as i64));
        return;
    }
    let mut b = zmij::Buffer::new();
    s.push_str(b.format_finite(v));
}

/// [`push_number`], but NaN written as `NaN` (the missing value of the MOT and CSV tables).
#[inline]
pub fn push_number_or_nan(s: &mut String, v: f64) {
    if v.is_nan() {
        s.push_str("NaN");
    } else {
        push_number(s, v);
    }
}

/// [`push_number`] into a new String.
pub fn format_number(v: f64) -> String {
    let mut s = String::new();
    push_number(&mut s, v);
    s
}

/// 10⁰ … 10¹⁹ (every power up to 10²² is exact in an f64; [`parse_f64`] reads at most 19
/// digits, so at most 19 of them after the point).
const POW10: [f64; 20] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19,
];

/// `s.parse::<f64>()`, the same value bit for bit and the same errors, faster for what the
/// readers mostly meet: an optional sign, digits, an optional point and digits
/// (`-350.61702`). Such a decimal m · 10⁻ᶠ with an integer m ≤ 2⁵³ and f ≤ 22 is m / 10ᶠ,
/// both operands exact in an f64 and the quotient rounded once (IEEE division), hence the
/// correctly rounded value (Clinger's fast path, which `str::parse` also takes, after its
/// more general scan). Everything else (exponents, more digits, `inf`, `NaN`, bad text)
/// goes to `str::parse`.
#[inline]
pub fn parse_f64(s: &str) -> Result<f64, std::num::ParseFloatError> {
    let b = s.as_bytes();
    let (neg, digits) = match b.first() {
        Some(b'-') => (true, &b[1..]),
        Some(b'+') => (false, &b[1..]),
        _ => (false, b),
    };
    let mut mant: u64 = 0;
    let mut n_digits = 0usize;
    let mut frac: Option<usize> = None;
    for &c in digits {
        match c {
            b'0'..=b'9' => {
                // at most 19 digits: m < 10¹⁹ < 2⁶⁴, no overflow
                if n_digits == 19 {
                    return s.parse();
                }
                mant = 10 * mant + u64::from(c - b'0');
                n_digits += 1;
                if let Some(f) = frac.as_mut() {
                    *f += 1;
                }
            }
            b'.' if frac.is_none() => frac = Some(0),
            _ => return s.parse(),
        }
    }
    // (f ≤ n_digits ≤ 19: within POW10)
    let f = frac.unwrap_or(0);
    if n_digits == 0 || mant > 1 << 53 {
        return s.parse();
    }
    let v = mant as f64 / POW10[f];
    Ok(if neg { -v } else { v })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A xorshift64 sequence from `seed` (test data, not statistics).
    fn xorshift(mut x: u64) -> impl FnMut() -> u64 {
        move || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x
        }
    }

    #[test]
    fn every_value_reads_back_exactly() {
        let mut next = xorshift(0x9E37_79B9_7F4A_7C15);
        for _ in 0..20_000 {
            let v = f64::from_bits(next());
            if !v.is_finite() {
                continue;
            }
            let t = format_number(v);
            assert_eq!(
                t.parse::<f64>().unwrap(),
                if v == 0.0 { 0.0 } else { v },
                "{t}"
            );
        }
        for v in [
            1.0,
            -3.0,
            100.0,
            123456789.0,
            -0.0,
            0.5,
            1e-7,
            2.5e20,
            -1e15,
        ] {
            assert_eq!(format_number(v).parse::<f64>().unwrap(), v);
        }
    }

    /// `parse_f64` against `str::parse` (the reference): the same bits, the same success.
    fn same_as_std(t: &str) {
        match (parse_f64(t), t.parse::<f64>()) {
            (Ok(a), Ok(b)) => assert_eq!(a.to_bits(), b.to_bits(), "{t:?}: {a} vs {b}"),
            (Err(_), Err(_)) => {}
            (a, b) => panic!("{t:?}: {a:?} vs {b:?}"),
        }
    }

    #[test]
    fn parse_is_std_parse_on_edge_cases() {
        for t in [
            "",
            "-",
            "+",
            ".",
            "-.",
            "0",
            "-0",
            "+0",
            "0.",
            ".0",
            "-0.0",
            "00012.50",
            "1.2.3",
            "1e5",
            "1E-5",
            "-3.5e+2",
            "inf",
            "-inf",
            "NaN",
            "nan",
            "infinity",
            " 1",
            "1 ",
            "1,5",
            "--1",
            "+-1",
            "0x10",
            "9007199254740992",
            "9007199254740993",
            "9007199254740993.0",
            "900719925474099.3",
            "1234567890123456789",
            "12345678901234567890",
            "0.0000000000000000000001",
            "0.00000000000000000000001",
            "1.7976931348623157",
            "4.9e-324",
            "-350.61702",
            "398.226576",
            "0.010000",
            "123456789012345678.9",
            "1.00000000000000000000000001",
            "١",
        ] {
            same_as_std(t);
        }
    }

    #[test]
    fn parse_is_std_parse_on_random_decimals() {
        // decimals as the writers of mocap tables make them (fixed decimals, shortest
        // round-trip, %g) and random digit strings with a point anywhere
        let mut next = xorshift(0x2545_F491_4F6C_DD1D);
        for _ in 0..200_000 {
            let r = next();
            let v = f64::from_bits(next());
            let w = (r % 2_000_001) as f64 / 1000.0 - 1000.0;
            for t in [
                format!("{w:.6}"),
                format!("{:.3}", w * 7.77),
                format_number(w / 3.0),
                format_number(v),
                format!("{v}"),
                format!("{v:e}"),
            ] {
                same_as_std(&t);
            }
            let n = 1 + (r >> 20) as usize % 24;
            let mut t: String = (0..n)
                .map(|k| char::from(b'0' + ((r >> (k % 40)) % 10) as u8))
                .collect();
            t.insert((r >> 50) as usize % (n + 1), '.');
            if r & 1 == 1 {
                t.insert(0, '-');
            }
            same_as_std(&t);
        }
    }

    #[test]
    fn special_values() {
        assert_eq!(format_number(f64::NAN), "");
        assert_eq!(format_number(f64::INFINITY), "inf");
        assert_eq!(format_number(f64::NEG_INFINITY), "-inf");
        assert_eq!(format_number(-0.0), "0");
        assert_eq!(format_number(100.0), "100");
        assert_eq!(format_number(-42.0), "-42");
        assert_eq!(format_number(0.0125), "0.0125");
    }
}
