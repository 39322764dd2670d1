//! Formulas of scene files: data in x, y, t (Dirichlet velocities, initial states, exact
//! solutions, coefficients), parsed once by the `exmex` expression crate and evaluated many
//! times.
//!
//! Syntax is exmex's float syntax: `+ - * / ^`, parentheses, the functions sin, cos, tan,
//! asin, acos, atan, sinh, cosh, tanh, exp, ln, log10, log2, sqrt, cbrt, abs, signum, floor,
//! ceil, round, and the binary operators `a min b`, `a max b`. Names: the coordinates `x`,
//! `y`, the time `t`, the scene's `[parameters]`, and the constants `pi` (also `PI`, `π`), `E`
//! / `e`, `TAU`.

use std::collections::BTreeMap;

use exmex::{Express, FlatEx, FloatOpsFactory, MatchLiteral};

/// Number literals with an optional exponent (`0.41`, `.5`, `1e-3`, `2.5E+2`): exmex's
/// default matcher knows no exponents, and scene files write small numbers that way.
#[derive(Clone, Debug, Default, PartialEq, Eq, PartialOrd, Ord)]
pub struct DecimalLiteral;

impl MatchLiteral for DecimalLiteral {
    fn is_literal(text: &str) -> Option<&str> {
        let b = text.as_bytes();
        let digits = |mut i: usize| {
            while i < b.len() && b[i].is_ascii_digit() {
                i += 1;
            }
            i
        };
        let int_end = digits(0);
        let mut end = int_end;
        if end < b.len() && b[end] == b'.' {
            let frac_end = digits(end + 1);
            if int_end == 0 && frac_end == end + 1 {
                return None; // a lone "."
            }
            end = frac_end;
        }
        if end == 0 {
            return None;
        }
        if end < b.len() && (b[end] == b'e' || b[end] == b'E') {
            let mut i = end + 1;
            if i < b.len() && (b[i] == b'+' || b[i] == b'-') {
                i += 1;
            }
            let exp_end = digits(i);
            // "2e" followed by no digits: the number is 2 (and e is Euler's number after it)
            if exp_end > i {
                end = exp_end;
            }
        }
        Some(&text[..end])
    }
}

type Expression = FlatEx<f64, FloatOpsFactory<f64>, DecimalLiteral>;

/// Why a formula was rejected.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum FormulaError {
    #[error("formula `{text}` is not valid: {message}")]
    Syntax { text: String, message: String },
    #[error("formula `{text}` uses `{name}`, which is not defined; it may use {allowed}")]
    UnknownName {
        text: String,
        name: String,
        allowed: String,
    },
    #[error("formula `{text}` may not depend on {which}")]
    NotConstant { text: String, which: String },
}

/// Where each variable of the compiled expression comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Slot {
    X,
    Y,
    T,
    Value(f64),
}

/// A compiled formula f(x, y, t).
#[derive(Debug, Clone)]
pub struct Formula {
    text: String,
    /// Boxed: exmex keeps its nodes in large inline arrays (~20 kB per expression).
    expr: Box<Expression>,
    /// One slot per variable of `expr`, in exmex's (sorted) variable order.
    slots: Vec<Slot>,
}

/// The names a formula may use besides the parameters.
pub const COORDINATES: [&str; 3] = ["x", "y", "t"];

impl Formula {
    /// Parses `text`; names other than x, y, t and `pi` are looked up in `parameters`.
    pub fn compile(text: &str, parameters: &BTreeMap<String, f64>) -> Result<Self, FormulaError> {
        let expr = Expression::parse(text).map_err(|e| FormulaError::Syntax {
            text: text.to_string(),
            message: e.msg().to_string(),
        })?;
        let mut slots = Vec::new();
        for name in expr.var_names() {
            let slot = match name.as_str() {
                "x" => Slot::X,
                "y" => Slot::Y,
                "t" => Slot::T,
                "pi" => Slot::Value(std::f64::consts::PI),
                other => match parameters.get(other) {
                    Some(v) => Slot::Value(*v),
                    None => {
                        let mut allowed: Vec<String> =
                            COORDINATES.iter().map(|s| s.to_string()).collect();
                        allowed.extend(parameters.keys().cloned());
                        allowed.push("pi".into());
                        return Err(FormulaError::UnknownName {
                            text: text.to_string(),
                            name: other.to_string(),
                            allowed: allowed.join(", "),
                        });
                    }
                },
            };
            slots.push(slot);
        }
        Ok(Self {
            text: text.to_string(),
            expr: Box::new(expr),
            slots,
        })
    }

    /// A formula that must be a constant (parameters and `pi` allowed, no x, y, t); returns
    /// its value.
    pub fn constant(text: &str, parameters: &BTreeMap<String, f64>) -> Result<f64, FormulaError> {
        let f = Self::compile(text, parameters)?;
        let vars: Vec<&str> = f
            .slots
            .iter()
            .zip(f.expr.var_names())
            .filter(|(s, _)| !matches!(s, Slot::Value(_)))
            .map(|(_, n)| n.as_str())
            .collect();
        if !vars.is_empty() {
            return Err(FormulaError::NotConstant {
                text: text.to_string(),
                which: vars.join(", "),
            });
        }
        Ok(f.eval([0.0, 0.0], 0.0))
    }

    pub fn text(&self) -> &str {
        &self.text
    }

    /// Whether the value depends on t.
    pub fn depends_on_time(&self) -> bool {
        self.slots.contains(&Slot::T)
    }

    /// f(p, t); NaN if the evaluation fails (it cannot for a compiled formula with its
    /// variables supplied).
    pub fn eval(&self, p: [f64; 2], t: f64) -> f64 {
        let value = |s: &Slot| match *s {
            Slot::X => p[0],
            Slot::Y => p[1],
            Slot::T => t,
            Slot::Value(v) => v,
        };
        // formulas have few variables: keep them on the stack
        let mut buf = [0.0; 16];
        let result = if self.slots.len() <= buf.len() {
            for (b, s) in buf.iter_mut().zip(&self.slots) {
                *b = value(s);
            }
            self.expr.eval(&buf[..self.slots.len()])
        } else {
            let vars: Vec<f64> = self.slots.iter().map(value).collect();
            self.expr.eval(&vars)
        };
        result.unwrap_or(f64::NAN)
    }
}

/// A velocity given by two formulas.
#[derive(Debug, Clone)]
pub struct VectorFormula(pub [Formula; 2]);

impl VectorFormula {
    pub fn eval(&self, p: [f64; 2], t: f64) -> [f64; 2] {
        [self.0[0].eval(p, t), self.0[1].eval(p, t)]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> BTreeMap<String, f64> {
        BTreeMap::from([("H".to_string(), 0.41), ("Um".to_string(), 1.5)])
    }

    #[test]
    fn evaluates_coordinates_time_parameters_and_pi() {
        let f = Formula::compile("4*Um*y*(H-y)/H^2 * sin(pi*t/8) + x", &params()).unwrap();
        let (x, y, t) = (0.3, 0.2, 1.7);
        let expect = 4.0 * 1.5 * y * (0.41 - y) / (0.41f64 * 0.41)
            * (std::f64::consts::PI * t / 8.0).sin()
            + x;
        assert!((f.eval([x, y], t) - expect).abs() < 1e-14);
        assert!(f.depends_on_time());
        assert!(!Formula::compile("x*y", &params())
            .unwrap()
            .depends_on_time());
        assert_eq!(
            Formula::compile("1/2", &params())
                .unwrap()
                .eval([0.0; 2], 0.0),
            0.5
        );
        assert_eq!(
            Formula::compile("t min 1", &params())
                .unwrap()
                .eval([0.0; 2], 3.0),
            1.0
        );
        assert_eq!(Formula::constant("2*Um/3", &params()).unwrap(), 1.0);
        for (text, value) in [
            ("1e-3", 1e-3),
            ("2.5E+2*2", 500.0),
            (".5", 0.5),
            ("3.", 3.0),
        ] {
            assert_eq!(Formula::constant(text, &params()).unwrap(), value, "{text}");
        }
    }

    #[test]
    fn rejects_bad_syntax_unknown_names_and_non_constants() {
        assert!(matches!(
            Formula::compile("4*y*(0.41-y", &params()),
            Err(FormulaError::Syntax { .. })
        ));
        let e = Formula::compile("z + x", &params()).unwrap_err();
        assert_eq!(
            e.to_string(),
            "formula `z + x` uses `z`, which is not defined; it may use x, y, t, H, Um, pi"
        );
        assert!(matches!(
            Formula::constant("x + 1", &params()),
            Err(FormulaError::NotConstant { .. })
        ));
    }
}
