//! Reward expressions over frame columns: `+ - * / ^`, numbers, parentheses, column names
//! (`observation.x`, `observation.wrench[2]`), `prev(c)` (the column at frame t instead of t+1),
//! `abs`, `sqrt`, `exp`, and over a vector column `norm`, `sum`, `max`, `min`. The reward of frame t
//! is earned by the step t → t+1: names read frame t+1, `prev(...)` frame t.

use super::Frames;

#[derive(Clone, Debug, PartialEq)]
pub enum Expr {
    Number(f64),
    /// A column at frame t+1 (`prev`: at frame t), one element or (for the reductions) all.
    Column {
        name: String,
        index: Option<usize>,
        prev: bool,
    },
    Neg(Box<Expr>),
    Binary(char, Box<Expr>, Box<Expr>),
    Call(String, Box<Expr>),
}

const SCALAR_FNS: [&str; 3] = ["abs", "sqrt", "exp"];
const VECTOR_FNS: [&str; 4] = ["norm", "sum", "max", "min"];

/// Why an expression does not parse, or does not apply to an episode's columns.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ExprError {
    #[error("at character {at}: expected {expected}")]
    Syntax { at: usize, expected: &'static str },
    #[error("at character {at}: {text:?} is not a number")]
    Number { at: usize, text: String },
    #[error("unknown function {name:?} (prev, abs, sqrt, exp, norm, sum, max, min)")]
    Function { name: String },
    #[error("no column {name:?}; the frames hold {}", .columns.join(", "))]
    NoColumn { name: String, columns: Vec<String> },
    #[error("{name}[{index}]: the column holds {width} values")]
    Index { name: String, index: usize, width: usize },
    #[error(
        "{name} holds {width} values: index it ({name}[0]) or reduce it (norm, sum, max, min)"
    )]
    Vector { name: String, width: usize },
    #[error("{function}(...) takes a column, like {function}(observation.tactile)")]
    ReductionArgument { function: String },
}

struct Parser<'a> {
    s: &'a [u8],
    i: usize,
}

impl Parser<'_> {
    fn ws(&mut self) {
        while self.i < self.s.len() && self.s[self.i].is_ascii_whitespace() {
            self.i += 1;
        }
    }

    fn eat(&mut self, c: u8) -> bool {
        self.ws();
        if self.s.get(self.i) == Some(&c) {
            self.i += 1;
            true
        } else {
            false
        }
    }

    fn err(&self, expected: &'static str) -> ExprError {
        ExprError::Syntax { at: self.i + 1, expected }
    }

    /// A left-associative chain of `next` joined by any of `ops`.
    fn chain(
        &mut self,
        ops: &[u8],
        next: fn(&mut Self) -> Result<Expr, ExprError>,
    ) -> Result<Expr, ExprError> {
        let mut e = next(self)?;
        while let Some(&op) = ops.iter().find(|&&op| self.eat(op)) {
            e = Expr::Binary(op as char, Box::new(e), Box::new(next(self)?));
        }
        Ok(e)
    }

    fn expr(&mut self) -> Result<Expr, ExprError> {
        self.chain(b"+-", Self::term)
    }

    fn term(&mut self) -> Result<Expr, ExprError> {
        self.chain(b"*/", Self::power)
    }

    fn power(&mut self) -> Result<Expr, ExprError> {
        let base = self.unary()?;
        if self.eat(b'^') {
            return Ok(Expr::Binary('^', Box::new(base), Box::new(self.power()?)));
        }
        Ok(base)
    }

    fn unary(&mut self) -> Result<Expr, ExprError> {
        if self.eat(b'-') {
            return Ok(Expr::Neg(Box::new(self.unary()?)));
        }
        self.primary()
    }

    fn name(&mut self) -> String {
        self.ws();
        let start = self.i;
        while self.i < self.s.len()
            && (self.s[self.i].is_ascii_alphanumeric() || b"._".contains(&self.s[self.i]))
        {
            self.i += 1;
        }
        String::from_utf8_lossy(&self.s[start..self.i]).into_owned()
    }

    fn column(&mut self, prev: bool) -> Result<Expr, ExprError> {
        let name = self.name();
        if name.is_empty() {
            return Err(self.err("a column name"));
        }
        let index = if self.eat(b'[') {
            self.ws();
            let start = self.i;
            while self.i < self.s.len() && self.s[self.i].is_ascii_digit() {
                self.i += 1;
            }
            let n = std::str::from_utf8(&self.s[start..self.i])
                .unwrap_or("")
                .parse()
                .map_err(|_| self.err("an index"))?;
            if !self.eat(b']') {
                return Err(self.err("`]`"));
            }
            Some(n)
        } else {
            None
        };
        Ok(Expr::Column { name, index, prev })
    }

    fn primary(&mut self) -> Result<Expr, ExprError> {
        if self.eat(b'(') {
            let e = self.expr()?;
            return if self.eat(b')') { Ok(e) } else { Err(self.err("`)`")) };
        }
        self.ws();
        let start = self.i;
        if self.s.get(self.i).is_some_and(|c| c.is_ascii_digit() || *c == b'.') {
            while self.i < self.s.len()
                && (self.s[self.i].is_ascii_digit()
                    || b".eE".contains(&self.s[self.i])
                    || (b"+-".contains(&self.s[self.i]) && b"eE".contains(&self.s[self.i - 1])))
            {
                self.i += 1;
            }
            let text = std::str::from_utf8(&self.s[start..self.i]).unwrap_or("");
            return text
                .parse()
                .map(Expr::Number)
                .map_err(|_| ExprError::Number { at: start + 1, text: text.to_owned() });
        }
        let save = self.i;
        let name = self.name();
        if self.eat(b'(') {
            let arg = if name == "prev" { self.column(true)? } else { self.expr()? };
            if !self.eat(b')') {
                return Err(self.err("`)`"));
            }
            return match name.as_str() {
                "prev" => Ok(arg),
                f if SCALAR_FNS.contains(&f) || VECTOR_FNS.contains(&f) => {
                    Ok(Expr::Call(f.to_owned(), Box::new(arg)))
                }
                other => Err(ExprError::Function { name: other.to_owned() }),
            };
        }
        self.i = save;
        self.column(false)
    }
}

pub fn parse(text: &str) -> Result<Expr, ExprError> {
    let mut p = Parser { s: text.as_bytes(), i: 0 };
    let e = p.expr()?;
    p.ws();
    if p.i != p.s.len() {
        return Err(p.err("an operator or the end"));
    }
    Ok(e)
}

impl Expr {
    /// The value for the step t → t+1 (`next` is t+1, or t on the last frame).
    pub fn eval(&self, cols: &Frames, t: usize, next: usize) -> Result<f64, ExprError> {
        Ok(match self {
            Expr::Number(v) => *v,
            Expr::Column { name, index, prev } => {
                let values = self.values(cols, if *prev { t } else { next })?;
                match (index, values.len()) {
                    (Some(i), n) => *values.get(*i).ok_or_else(|| ExprError::Index {
                        name: name.clone(),
                        index: *i,
                        width: n,
                    })?,
                    (None, 1) => values[0],
                    (None, n) => return Err(ExprError::Vector { name: name.clone(), width: n }),
                }
            }
            Expr::Neg(e) => -e.eval(cols, t, next)?,
            Expr::Binary(op, a, b) => {
                let (a, b) = (a.eval(cols, t, next)?, b.eval(cols, t, next)?);
                match op {
                    '+' => a + b,
                    '-' => a - b,
                    '*' => a * b,
                    '/' => a / b,
                    _ => a.powf(b),
                }
            }
            Expr::Call(f, arg) if VECTOR_FNS.contains(&f.as_str()) => {
                let Expr::Column { prev, index: None, .. } = arg.as_ref() else {
                    return Err(ExprError::ReductionArgument { function: f.clone() });
                };
                let v = arg.values(cols, if *prev { t } else { next })?;
                match f.as_str() {
                    "norm" => v.iter().map(|x| x * x).sum::<f64>().sqrt(),
                    "sum" => v.iter().sum(),
                    "max" => v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
                    _ => v.iter().copied().fold(f64::INFINITY, f64::min),
                }
            }
            Expr::Call(f, arg) => {
                let x = arg.eval(cols, t, next)?;
                match f.as_str() {
                    "abs" => x.abs(),
                    "sqrt" => x.sqrt(),
                    _ => x.exp(),
                }
            }
        })
    }

    fn values<'a>(&self, cols: &'a Frames, frame: usize) -> Result<&'a [f64], ExprError> {
        let Expr::Column { name, .. } = self else { unreachable!("called on columns") };
        let (v, w) = cols.get(name).ok_or_else(|| ExprError::NoColumn {
            name: name.clone(),
            columns: cols.keys().cloned().collect(),
        })?;
        Ok(&v[frame * w..(frame + 1) * w])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn evaluates_against_closed_forms() {
        let cols: Frames = [
            ("observation.x".to_owned(), (vec![0.0, 0.004, 0.010], 1)),
            ("observation.f".to_owned(), (vec![3.0, 4.0, 0.0, 0.0, 1.0, 2.0], 2)),
        ]
        .into_iter()
        .collect();
        let e = parse("5 * (observation.x - prev(observation.x)) * 1000 - 0.1").unwrap();
        assert!((e.eval(&cols, 0, 1).unwrap() - (5.0 * 4.0 - 0.1)).abs() < 1e-12);
        let e =
            parse("-(2 * norm(prev(observation.f))^2 + observation.f[1]) + abs(-1.5e-1)").unwrap();
        assert!((e.eval(&cols, 0, 2).unwrap() - (-(2.0 * 25.0 + 2.0) + 0.15)).abs() < 1e-12);
        assert_eq!(
            parse("observation.f").unwrap().eval(&cols, 0, 1).unwrap_err(),
            ExprError::Vector { name: "observation.f".into(), width: 2 }
        );
        assert_eq!(parse("foo(1)").unwrap_err(), ExprError::Function { name: "foo".into() });
        assert!(matches!(parse("1 +"), Err(ExprError::Syntax { at: 4, .. })));
        assert!(matches!(parse("1.2.3"), Err(ExprError::Number { at: 1, .. })));
        assert!(matches!(
            parse("observation.y").unwrap().eval(&cols, 0, 1),
            Err(ExprError::NoColumn { .. })
        ));
        assert!(matches!(
            parse("observation.f[2]").unwrap().eval(&cols, 0, 1),
            Err(ExprError::Index { index: 2, width: 2, .. })
        ));
    }
}
