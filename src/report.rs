//! How figures read in logs, the dashboard and reports: durations, rates
//! and numbers of any size, in one place for every room that prints them.

use std::time::Duration;

/// Which row of the exit-code table an error belongs to (the command line
/// turns it into the code, in one place).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Failure {
    /// bad input, found before anything is rendered (exit 2)
    Input,
    /// a failure while running: a plugin failed, an output could not be written (exit 1)
    Running,
}

/// The exit codes, decided here alone (`snell --help` says what each means).
pub mod exit {
    use super::Failure;

    /// done
    pub const DONE: i32 = 0;
    /// stopped after a pass (`q`, Ctrl-C, SIGTERM)
    pub const STOPPED: i32 = 130;

    /// The code of an error of kind `f`.
    pub fn of(f: Failure) -> i32 {
        match f {
            Failure::Input => 2,
            Failure::Running => 1,
        }
    }

    /// Bad input (an argument, a pipeline, a scene).
    pub fn input() -> i32 {
        of(Failure::Input)
    }
}

/// `1h02m03s`, `4m05s`, `6.7s`.
pub fn fmt_duration(d: Duration) -> String {
    let s = d.as_secs_f64();
    if s < 60.0 {
        format!("{s:.1}s")
    } else if s < 3600.0 {
        format!("{}m{:02}s", (s / 60.0) as u64, (s % 60.0) as u64)
    } else {
        format!(
            "{}h{:02}m{:02}s",
            (s / 3600.0) as u64,
            ((s % 3600.0) / 60.0) as u64,
            (s % 60.0) as u64
        )
    }
}

/// `12.3M`, `456.7k`, `89`.
pub fn fmt_rate(x: f64) -> String {
    if x >= 1e6 {
        format!("{:.2}M", x / 1e6)
    } else if x >= 1e3 {
        format!("{:.1}k", x / 1e3)
    } else {
        format!("{x:.0}")
    }
}

/// A number to 3 significant digits, in scientific notation outside [0.01, 1e4).
pub fn sci(x: f64) -> String {
    let a = x.abs();
    if x == 0.0 {
        "0".into()
    } else if (0.01..1e4).contains(&a) {
        let decimals = (2 - a.log10().floor() as i32).max(0) as usize;
        format!("{x:.decimals$}")
    } else {
        format!("{x:.2e}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sci_keeps_three_significant_digits() {
        assert_eq!(sci(0.0), "0");
        assert_eq!(sci(46.143), "46.1");
        assert_eq!(sci(1.0), "1.00");
        assert_eq!(sci(0.0123), "0.0123");
        assert_eq!(sci(999.4), "999");
        assert_eq!(sci(1.3e8), "1.30e8");
    }

    #[test]
    fn durations_and_rates_read_short() {
        assert_eq!(fmt_duration(Duration::from_secs_f64(6.72)), "6.7s");
        assert_eq!(fmt_duration(Duration::from_secs(245)), "4m05s");
        assert_eq!(fmt_duration(Duration::from_secs(3723)), "1h02m03s");
        assert_eq!(fmt_rate(1.234e7), "12.34M");
        assert_eq!(fmt_rate(4567.0), "4.6k");
        assert_eq!(fmt_rate(89.0), "89");
    }
}

/// `; did you mean `x`?` when one of `known` is within two edits of `word`
/// (the typo a user makes: `difuse`, `integrater`), else nothing.
pub fn did_you_mean<'a>(word: &str, known: impl IntoIterator<Item = &'a str>) -> String {
    known
        .into_iter()
        .filter(|k| *k != word)
        .map(|k| (strsim::damerau_levenshtein(word, k), k))
        .filter(|&(d, k)| d <= 2 && d < k.len())
        .min()
        .map(|(_, k)| format!("; did you mean `{k}`?"))
        .unwrap_or_default()
}

#[cfg(test)]
mod suggestion_tests {
    use super::did_you_mean;

    #[test]
    fn suggests_the_nearest_name_within_two_edits() {
        let known = ["diffuse", "ggx", "phong", "gltf-pbr"];
        assert_eq!(did_you_mean("difuse", known), "; did you mean `diffuse`?");
        assert_eq!(did_you_mean("phnog", known), "; did you mean `phong`?");
        assert_eq!(did_you_mean("lambert", known), "");
        assert_eq!(did_you_mean("diffuse", known), "");
    }
}

/// `3.2 GiB`, `12.0 MiB`, `512 KiB`, `80 B`.
pub fn fmt_bytes(b: u64) -> String {
    const K: f64 = 1024.0;
    let x = b as f64;
    if x >= K * K * K {
        format!("{:.1} GiB", x / (K * K * K))
    } else if x >= K * K {
        format!("{:.1} MiB", x / (K * K))
    } else if x >= K {
        format!("{:.0} KiB", x / K)
    } else {
        format!("{b} B")
    }
}

/// `n` and the noun for it: "1 pass", "3 passes".
pub fn count(n: usize, one: &str, many: &str) -> String {
    if n == 1 {
        format!("1 {one}")
    } else {
        format!("{n} {many}")
    }
}
