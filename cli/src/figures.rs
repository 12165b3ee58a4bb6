//! Numbers as people read them on axes and in panes.

/// Two significant digits, without float noise or trailing zeros: 0.0062, 0.13, 25, 1300.
pub fn two_digits(v: f64) -> String {
    if !(v > 0.0) || !v.is_finite() {
        return "0".into();
    }
    let digits = (1 - v.log10().floor() as i32).max(0) as usize;
    let s = format!("{v:.digits$}");
    if digits > 0 {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn two_significant_digits() {
        assert_eq!(super::two_digits(0.009_99), "0.01");
        assert_eq!(super::two_digits(0.006_24), "0.0062");
        assert_eq!(super::two_digits(0.13), "0.13");
        assert_eq!(super::two_digits(0.3000000000004), "0.3");
        assert_eq!(super::two_digits(25.4), "25");
        assert_eq!(super::two_digits(0.0), "0");
    }
}
