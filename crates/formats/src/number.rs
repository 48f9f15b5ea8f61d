//! Number formatting for the text writers: the shortest decimal that reads back to the same
//! f64 (the Żmij algorithm, crate `zmij`), without an allocation per value.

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_value_reads_back_exactly() {
        let mut x = 0x9E37_79B9_7F4A_7C15u64;
        for _ in 0..20_000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let v = f64::from_bits(x);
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
