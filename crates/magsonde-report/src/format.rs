//! Number formatting shared by every text, Markdown and HTML renderer: one
//! home per formatter. No function here ever prints `NaN` or `inf`: an
//! undefined number prints as "—".

use magsonde_est::calib::Estimate;

/// `x` with `prec` decimals, "—" if undefined. A negative zero prints as 0.
///
/// ```
/// use magsonde_report::format::num;
/// assert_eq!(num(-80.874, 2), "-80.87");
/// assert_eq!(num(-0.001, 2), "0.00");
/// assert_eq!(num(f64::NAN, 2), "—");
/// ```
pub fn num(x: f64, prec: usize) -> String {
    if x.is_finite() {
        let s = format!("{x:.prec$}");
        if s.starts_with('-') && s[1..].chars().all(|c| c == '0' || c == '.') {
            s[1..].to_owned()
        } else {
            s
        }
    } else {
        "—".to_owned()
    }
}

/// A standard error: `prec` decimals, or two significant digits in scientific
/// form when that would print as zero; "—" if undefined.
pub fn std_err(x: f64, prec: usize) -> String {
    if x.is_finite() && x != 0.0 && x.abs() < 0.5 * 10f64.powi(-(prec as i32)) {
        format!("{x:.1e}")
    } else {
        num(x, prec)
    }
}

/// [`num`] of an optional value, "—" for `None`.
pub fn opt_num(x: Option<f64>, prec: usize) -> String {
    x.map_or_else(|| "—".to_owned(), |v| num(v, prec))
}

/// A p-value as a table cell, the one p-value rule of every output (tables, sentences,
/// warnings): four decimals from 10⁻⁴ up (`0.0123`), two significant digits below
/// (`1.4e-7`), `< 1e-300` for a tail that underflows to 0, `—` when undefined.
///
/// ```
/// use magsonde_report::format::p_value;
/// assert_eq!(p_value(0.5), "0.5000");
/// assert_eq!(p_value(1.4e-7), "1.4e-7");
/// assert_eq!(p_value(0.0), "< 1e-300");
/// assert_eq!(p_value(f64::NAN), "—");
/// ```
#[must_use]
pub fn p_value(p: f64) -> String {
    if !p.is_finite() {
        "—".to_owned()
    } else if p <= 0.0 {
        "< 1e-300".to_owned()
    } else if p < 1e-4 {
        format!("{p:.1e}")
    } else {
        format!("{p:.4}")
    }
}

/// A p-value after "p" in a sentence ([`p_value`]'s rule): `= 0.0123`, `= 1.4e-7`,
/// `< 1e-300`, `= —`.
///
/// ```
/// use magsonde_report::format::p_relation;
/// assert_eq!(format!("p {}", p_relation(0.0123)), "p = 0.0123");
/// assert_eq!(format!("p {}", p_relation(0.0)), "p < 1e-300");
/// ```
#[must_use]
pub fn p_relation(p: f64) -> String {
    let v = p_value(p);
    if v.starts_with('<') {
        v
    } else {
        format!("= {v}")
    }
}

/// `value ± se [lo, hi]`.
pub fn estimate(e: &Estimate, prec: usize) -> String {
    format!(
        "{} ± {} [{}, {}]",
        num(e.value, prec),
        num(e.std_error, prec),
        num(e.ci_low, prec),
        num(e.ci_high, prec)
    )
}

/// `y = s x + c` with the coefficients rounded to `prec` decimals.
///
/// ```
/// use magsonde_report::format::line_eq;
/// assert_eq!(line_eq(11.3317, 0.0772, 2), "y = 11.33x + 0.08");
/// assert_eq!(line_eq(11.9359, -0.0137, 2), "y = 11.94x - 0.01");
/// assert_eq!(line_eq(1.0, -0.001, 2), "y = 1.00x + 0.00");
/// ```
pub fn line_eq(slope: f64, intercept: f64, prec: usize) -> String {
    let c = num(intercept.abs(), prec);
    let sign = if intercept < 0.0 && c.chars().any(|ch| ch.is_ascii_digit() && ch != '0') {
        "-"
    } else {
        "+"
    };
    format!("y = {}x {sign} {c}", num(slope, prec))
}

/// Shortest readable form of a swept or configured value: at most 6
/// decimals, trailing zeros removed.
///
/// ```
/// use magsonde_report::format::short;
/// assert_eq!(short(16.0), "16");
/// assert_eq!(short(2.5), "2.5");
/// ```
pub fn short(v: f64) -> String {
    let s = format!("{v:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    s.to_owned()
}

/// A user's string (a file name, a scenario's name or description, a
/// column name) as Markdown text: every ASCII punctuation character that
/// Markdown could read as syntax (emphasis, links, images, code, raw HTML,
/// headings, tables) is backslash-escaped, so the rendered page shows the
/// string as it was written and nothing in it becomes markup. Line breaks
/// become spaces.
pub fn markdown_text(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '\\' | '`' | '*' | '_' | '{' | '}' | '[' | ']' | '(' | ')' | '#' | '+' | '-' | '.'
            | '!' | '|' | '<' | '>' | '~' | '&' | '"' | '\'' | ':' | '=' => {
                out.push('\\');
                out.push(c);
            }
            '\n' | '\r' => out.push(' '),
            c => out.push(c),
        }
    }
    out
}

/// The first letter in upper case.
///
/// ```
/// use magsonde_report::format::capitalize;
/// assert_eq!(capitalize("data set 2"), "Data set 2");
/// assert_eq!(capitalize(""), "");
/// ```
pub fn capitalize(s: &str) -> String {
    let mut c = s.chars();
    c.next()
        .map(|f| f.to_uppercase().collect::<String>() + c.as_str())
        .unwrap_or_default()
}

/// A number in a fixed-width table cell: 4 decimals when readable
/// (10⁻³ ≤ |x| < 10⁶, or 0), else 3 significant decimals in scientific form;
/// "—" if undefined.
///
/// ```
/// use magsonde_report::format::cell;
/// assert_eq!(cell(9.76216), "9.7622");
/// assert_eq!(cell(1.5e-7), "1.500e-7");
/// assert_eq!(cell(f64::INFINITY), "—");
/// ```
pub fn cell(x: f64) -> String {
    let a = x.abs();
    if !x.is_finite() {
        "—".to_owned()
    } else if x == 0.0 || (1e-3..1e6).contains(&a) {
        format!("{x:.4}")
    } else {
        format!("{x:.3e}")
    }
}

/// [`cell`] of an optional value, "—" for `None`.
pub fn opt_cell(x: Option<f64>) -> String {
    x.map_or_else(|| "—".to_owned(), cell)
}

/// A Fieller confidence set with `prec` decimals: `[lo, hi]`,
/// `(−∞, lo] ∪ [hi, ∞)` or `(−∞, ∞)`.
///
/// ```
/// use magsonde_est::calib::FiellerSet;
/// use magsonde_report::format::fieller;
/// assert_eq!(fieller(&FiellerSet::Bounded { low: 0.81, high: 0.887 }, 3), "[0.810, 0.887]");
/// assert_eq!(fieller(&FiellerSet::Complement { low: -2.0, high: 3.0 }, 1), "(−∞, -2.0] ∪ [3.0, ∞)");
/// assert_eq!(fieller(&FiellerSet::WholeLine, 2), "(−∞, ∞)");
/// ```
pub fn fieller(set: &magsonde_est::calib::FiellerSet, prec: usize) -> String {
    use magsonde_est::calib::FiellerSet;
    match *set {
        FiellerSet::Bounded { low, high } => format!("[{}, {}]", num(low, prec), num(high, prec)),
        FiellerSet::Complement { low, high } => {
            format!("(−∞, {}] ∪ [{}, ∞)", num(low, prec), num(high, prec))
        }
        FiellerSet::WholeLine => "(−∞, ∞)".to_owned(),
    }
}

/// The sensor geometry in words: `orthogonal sensor (Eq 3)` or
/// `inclined sensor at θ2 = 75° (Eq 4/5)`.
///
/// ```
/// use magsonde_est::calib::SensorGeometry;
/// use magsonde_report::format::geometry;
/// assert_eq!(geometry(&SensorGeometry::Inclined { mount_deg: 75.0 }), "inclined sensor at θ2 = 75° (Eq 4/5)");
/// assert_eq!(geometry(&SensorGeometry::Orthogonal), "orthogonal sensor (Eq 3)");
/// ```
pub fn geometry(g: &magsonde_est::calib::SensorGeometry) -> String {
    match *g {
        magsonde_est::calib::SensorGeometry::Orthogonal => "orthogonal sensor (Eq 3)".to_owned(),
        magsonde_est::calib::SensorGeometry::Inclined { mount_deg } => {
            format!("inclined sensor at θ2 = {mount_deg}° (Eq 4/5)")
        }
    }
}

/// A number with `sig` significant digits for the Monte Carlo summary tables: fixed
/// notation for 10⁻⁴ ≤ |x| < 10⁶, else scientific; `-` for undefined.
///
/// ```
/// use magsonde_report::format::format_number;
/// assert_eq!(format_number(Some(82.011111), 5), "82.011");
/// assert_eq!(format_number(Some(1.5e-7), 3), "1.50e-7");
/// assert_eq!(format_number(Some(f64::NAN), 3), "-");
/// ```
pub fn format_number(x: Option<f64>, sig: usize) -> String {
    let Some(v) = x.filter(|v| v.is_finite()) else {
        return "-".to_owned();
    };
    let sig = sig.max(1);
    if v == 0.0 {
        return "0".to_owned();
    }
    let e = v.abs().log10().floor() as i32;
    if (-4..6).contains(&e) {
        let decimals = (sig as i32 - 1 - e).max(0) as usize;
        format!("{v:.decimals$}")
    } else {
        format!("{v:.*e}", sig - 1)
    }
}

/// Shortest readable form of a parameter value: six significant digits (scientific
/// below 10⁻⁴ and from 10⁷), trailing zeros dropped. Not [`short`],
/// which keeps six decimals instead (123.456789 → "123.456789" there, "123.457"
/// here; 1e-5 → "0.00001" there, "1.00000e-5" here; −0 → "-0" there, "0" here).
///
/// ```
/// use magsonde_report::format::param_value;
/// assert_eq!(param_value(123.456789), "123.457");
/// assert_eq!(param_value(16.0), "16");
/// ```
pub fn param_value(v: f64) -> String {
    let s = magsonde_plot::format_sig(v, 6).replace('\u{2212}', "-");
    if s.contains('.') && !s.contains('e') && !s.contains('×') {
        s.trim_end_matches('0').trim_end_matches('.').to_owned()
    } else {
        s
    }
}

/// A value stated to `decimals` decimals (negative: rounded to tens,
/// hundreds…), as an ILAC-P14 rounding gives them.
///
/// ```
/// use magsonde_report::format::decimals;
/// assert_eq!(decimals(10_000.025, 3), "10000.025");
/// assert_eq!(decimals(1_200.0, -2), "1200");
/// ```
pub fn decimals(x: f64, decimals: i32) -> String {
    num(x, decimals.max(0) as usize)
}
