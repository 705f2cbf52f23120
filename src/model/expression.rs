//! A user-given stress potential: an expression in R, Ri, Ro, alpha, mu.
//!
//! The expression is parsed once by `exmex` into a flat expression over second-order dual
//! numbers ([`num_dual::Dual2_64`]: a value with its first and second derivative in R), so one
//! evaluation gives f, f' and f'' exactly (forward-mode differentiation, no symbolic derivative
//! expressions to evaluate). A small scan of the text before exmex ([`diagnose`]) names what is
//! wrong in the user's terms (the token and its position) instead of the parser's internals.
//!
//! The grammar (also in `restube threshold --help` and the README):
//!
//! ```text
//! numbers     2  0.5  .5  1e-3  2E+1
//! variables   R  Ri  Ro  alpha  mu
//! constants   pi (also PI, π)  e
//! operators   +  -  *  /  ^  ( )     precedence: ^ over * and / over + and -;
//!             a unary minus before an operand raised to a power is refused as ambiguous
//!             (write -(R^2) or (-R)^2), and so is a^b^c (write (a^b)^c or a^(b^c))
//! functions   sqrt exp ln log (= ln) log10 log2 sin cos tan asin acos atan sinh cosh tanh abs
//! ```
//! `abs(x)` is not differentiable where x = 0: there restube uses the derivative 0 (sign(0) = 0),
//! and if x changes sign inside the wall, f' or f'' jumps at that radius (tau_TT = f' is then
//! discontinuous); [`UserPotential::kinks`] finds such radii so the command line can say so.

use super::{ModelError, PotentialValues, Tube};
use exmex::prelude::*;
use exmex::{literal_matcher_from_pattern, BinOp, MakeOperators, MatchLiteral, Operator};
use num_dual::{Dual2_64, DualNum};
use std::fmt;
use std::str::FromStr;

/// The variable names a potential expression may use.
pub const VARIABLES: [&str; 5] = ["R", "Ri", "Ro", "alpha", "mu"];
/// The functions a potential expression may call.
pub const FUNCTIONS: [&str; 17] = [
    "sqrt", "exp", "ln", "log", "log10", "log2", "sin", "cos", "tan", "asin", "acos", "atan",
    "sinh", "cosh", "tanh", "abs", "cbrt",
];
/// The named constants.
pub const CONSTANTS: [&str; 4] = ["pi", "PI", "π", "e"];

/// f and its first two derivatives in R at one point, as exmex's value type.
#[derive(Clone, Copy, Debug)]
pub struct Jet(Dual2_64);

impl Default for Jet {
    fn default() -> Self {
        Jet(Dual2_64::from_re(0.0))
    }
}

impl FromStr for Jet {
    type Err = std::num::ParseFloatError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Ok(Jet(Dual2_64::from_re(s.parse()?)))
    }
}

impl Jet {
    fn is_constant(&self) -> bool {
        self.0.v1 == 0.0 && self.0.v2 == 0.0
    }
}

fn pow(a: Jet, b: Jet) -> Jet {
    if b.is_constant() {
        let e = b.0.re;
        // Integer powers of negative bases ((R - Ro)^2) must not go through ln.
        if e.fract() == 0.0 && e.abs() < 1e9 {
            Jet(a.0.powi(e as i32))
        } else {
            Jet(a.0.powf(e))
        }
    } else {
        Jet(a.0.powd(b.0))
    }
}

/// |x| with the derivative sign(x), 0 at x = 0 itself.
fn abs(a: Jet) -> Jet {
    let s = if a.0.re > 0.0 {
        1.0
    } else if a.0.re < 0.0 {
        -1.0
    } else {
        0.0
    };
    Jet(Dual2_64::new(a.0.re.abs(), s * a.0.v1, s * a.0.v2))
}

/// The operators of restube's expression grammar on [`Jet`]s (exmex's float set, less the
/// non-differentiable and binary-function ones, with dual-number arithmetic).
#[derive(Clone, Debug)]
pub struct JetOps;

impl MakeOperators<Jet> for JetOps {
    fn make<'a>() -> Vec<Operator<'a, Jet>> {
        let c = |x: f64| Jet(Dual2_64::from_re(x));
        vec![
            Operator::make_bin(
                "^",
                BinOp {
                    apply: pow,
                    prio: 4,
                    is_commutative: false,
                },
            ),
            Operator::make_bin(
                "*",
                BinOp {
                    apply: |a, b| Jet(a.0 * b.0),
                    prio: 2,
                    is_commutative: true,
                },
            ),
            Operator::make_bin(
                "/",
                BinOp {
                    apply: |a, b| Jet(a.0 / b.0),
                    prio: 3,
                    is_commutative: false,
                },
            ),
            Operator::make_bin_unary(
                "+",
                BinOp {
                    apply: |a, b| Jet(a.0 + b.0),
                    prio: 0,
                    is_commutative: true,
                },
                |a| a,
            ),
            Operator::make_bin_unary(
                "-",
                BinOp {
                    apply: |a, b| Jet(a.0 - b.0),
                    prio: 1,
                    is_commutative: false,
                },
                |a| Jet(-a.0),
            ),
            Operator::make_unary("abs", abs),
            Operator::make_unary("sin", |a| Jet(a.0.sin())),
            Operator::make_unary("cos", |a| Jet(a.0.cos())),
            Operator::make_unary("tan", |a| Jet(a.0.tan())),
            Operator::make_unary("asin", |a| Jet(a.0.asin())),
            Operator::make_unary("acos", |a| Jet(a.0.acos())),
            Operator::make_unary("atan", |a| Jet(a.0.atan())),
            Operator::make_unary("sinh", |a| Jet(a.0.sinh())),
            Operator::make_unary("cosh", |a| Jet(a.0.cosh())),
            Operator::make_unary("tanh", |a| Jet(a.0.tanh())),
            Operator::make_unary("exp", |a| Jet(a.0.exp())),
            Operator::make_unary("sqrt", |a| Jet(a.0.sqrt())),
            Operator::make_unary("cbrt", |a| Jet(a.0.cbrt())),
            Operator::make_unary("ln", |a| Jet(a.0.ln())),
            Operator::make_unary("log", |a| Jet(a.0.ln())),
            Operator::make_unary("log10", |a| Jet(a.0.log10())),
            Operator::make_unary("log2", |a| Jet(a.0.log2())),
            Operator::make_constant("pi", c(std::f64::consts::PI)),
            Operator::make_constant("PI", c(std::f64::consts::PI)),
            Operator::make_constant("π", c(std::f64::consts::PI)),
            Operator::make_constant("e", c(std::f64::consts::E)),
        ]
    }
}

/// The expression compiled once into a tree (constants folded), evaluated by recursion: the
/// subtrees that do not depend on R in plain f64, the others in dual numbers (with the cheap
/// dual-times-real forms where one operand is plain). About 5x faster than exmex's flat
/// evaluation of the same dual numbers, which keeps a user expression equal to a built-in
/// within about 2x of the built-in's cost. It is built from the token stream that [`diagnose`]
/// has checked, and used only after it has reproduced exmex's value at sample points
/// ([`UserPotential::parse`]); exmex stays the reference (and the fallback).
#[derive(Debug, Clone)]
struct Node {
    op: Op,
    /// Whether the subtree depends on R (the variable carrying the derivative).
    r: bool,
}

#[derive(Debug, Clone)]
enum Op {
    Const(f64),
    /// A variable (index into `VARIABLES`; 0 is R).
    Var(usize),
    Neg(Box<Node>),
    Add(Box<Node>, Box<Node>),
    Sub(Box<Node>, Box<Node>),
    Mul(Box<Node>, Box<Node>),
    Div(Box<Node>, Box<Node>),
    /// x^n for an integer constant n.
    PowI(Box<Node>, i32),
    Pow(Box<Node>, Box<Node>),
    /// A function, in duals and in plain numbers.
    Fun(fn(Jet) -> Jet, fn(f64) -> f64, Box<Node>),
}

/// x^y in plain numbers, as [`pow`] does it in duals.
fn pow_plain(x: f64, y: f64) -> f64 {
    if y.fract() == 0.0 && y.abs() < 1e9 {
        x.powi(y as i32)
    } else {
        x.powf(y)
    }
}

/// The plain-number form of a grammar function.
fn plain_fn(name: &str) -> Option<fn(f64) -> f64> {
    Some(match name {
        "abs" => f64::abs,
        "sin" => f64::sin,
        "cos" => f64::cos,
        "tan" => f64::tan,
        "asin" => f64::asin,
        "acos" => f64::acos,
        "atan" => f64::atan,
        "sinh" => f64::sinh,
        "cosh" => f64::cosh,
        "tanh" => f64::tanh,
        "exp" => f64::exp,
        "sqrt" => f64::sqrt,
        "cbrt" => f64::cbrt,
        "ln" | "log" => f64::ln,
        "log10" => f64::log10,
        "log2" => f64::log2,
        _ => return None,
    })
}

impl Node {
    fn leaf(op: Op) -> Node {
        let r = matches!(op, Op::Var(0));
        Node { op, r }
    }

    fn unary(op: fn(Box<Node>) -> Op, a: Node) -> Node {
        let r = a.r;
        Node {
            op: op(Box::new(a)),
            r,
        }
        .folded()
    }

    /// `make(self, other)`, folded when both are constants; x^n for integer constants n.
    fn fold(self, other: Node, make: fn(Box<Node>, Box<Node>) -> Op) -> Node {
        let r = self.r || other.r;
        Node {
            op: make(Box::new(self), Box::new(other)),
            r,
        }
        .folded()
    }

    fn folded(self) -> Node {
        let all_const = match &self.op {
            Op::Add(a, b) | Op::Sub(a, b) | Op::Mul(a, b) | Op::Div(a, b) | Op::Pow(a, b) => {
                a.constant().is_some() && b.constant().is_some()
            }
            Op::Neg(a) | Op::PowI(a, _) | Op::Fun(_, _, a) => a.constant().is_some(),
            _ => false,
        };
        if all_const {
            return Node::leaf(Op::Const(self.plain(&[0.0; 5])));
        }
        match self.op {
            Op::Pow(a, b) => match b.constant() {
                Some(e) if e.fract() == 0.0 && e.abs() < 1e9 => Node {
                    op: Op::PowI(a, e as i32),
                    r: self.r,
                },
                _ => Node {
                    op: Op::Pow(a, b),
                    r: self.r,
                },
            },
            op => Node { op, r: self.r },
        }
    }

    fn constant(&self) -> Option<f64> {
        match self.op {
            Op::Const(c) => Some(c),
            _ => None,
        }
    }

    /// The value of an R-independent subtree (or any subtree, ignoring derivatives).
    fn plain(&self, v: &[f64; 5]) -> f64 {
        match &self.op {
            Op::Const(c) => *c,
            Op::Var(i) => v[*i],
            Op::Neg(a) => -a.plain(v),
            Op::Add(a, b) => a.plain(v) + b.plain(v),
            Op::Sub(a, b) => a.plain(v) - b.plain(v),
            Op::Mul(a, b) => a.plain(v) * b.plain(v),
            Op::Div(a, b) => a.plain(v) / b.plain(v),
            Op::PowI(a, n) => a.plain(v).powi(*n),
            Op::Pow(a, b) => pow_plain(a.plain(v), b.plain(v)),
            Op::Fun(_, g, a) => g(a.plain(v)),
        }
    }
}

/// One instruction of the [`Tape`]: `P*` work on the stack of plain numbers (R-independent
/// values), `D*` on the stack of duals; `DxP` combines the dual below with the plain on top,
/// `PxD` the plain below... (operand order as written: `PSubD` is p - d).
#[derive(Debug, Clone, Copy)]
enum Ins {
    PConst(f64),
    PVar(usize),
    PNeg,
    PAdd,
    PSub,
    PMul,
    PDiv,
    PPowI(i32),
    PPow,
    PFun(fn(f64) -> f64),
    DR,
    DNeg,
    DAdd,
    DSub,
    DMul,
    DDiv,
    DSquare,
    DPowI(i32),
    DPow,
    DFun(fn(Jet) -> Jet),
    DAddP,
    DSubP,
    PSubD,
    DMulP,
    DDivP,
    PDivD,
    /// A dual base raised to a plain (non-integer) exponent, or a plain base to a dual one.
    DPowP,
    PPowD,
}

/// The deepest stack a tape may use (deeper expressions use the tree).
const STACK: usize = 10;

/// The compiled expression as a flat program over two small stacks: no recursion, no pointer
/// chasing, the dual/plain choice of every operation made once at compile time.
#[derive(Debug, Clone)]
struct Tape(Vec<Ins>);

impl Tape {
    fn new(node: &Node) -> Option<Tape> {
        let mut code = Vec::new();
        emit(node, &mut code);
        // Check the stack depths once.
        let (mut p, mut d, mut pmax, mut dmax) = (0i32, 0i32, 0, 0);
        for ins in &code {
            let (dp, dd) = match ins {
                Ins::PConst(_) | Ins::PVar(_) => (1, 0),
                Ins::PNeg | Ins::PPowI(_) | Ins::PFun(_) => (0, 0),
                Ins::PAdd | Ins::PSub | Ins::PMul | Ins::PDiv | Ins::PPow => (-1, 0),
                Ins::DR => (0, 1),
                Ins::DNeg | Ins::DSquare | Ins::DPowI(_) | Ins::DFun(_) => (0, 0),
                Ins::DAdd | Ins::DSub | Ins::DMul | Ins::DDiv | Ins::DPow => (0, -1),
                Ins::DAddP
                | Ins::DSubP
                | Ins::PSubD
                | Ins::DMulP
                | Ins::DDivP
                | Ins::PDivD
                | Ins::DPowP
                | Ins::PPowD => (-1, 0),
            };
            p += dp;
            d += dd;
            if p < 0 || d < 0 {
                return None;
            }
            pmax = pmax.max(p);
            dmax = dmax.max(d);
        }
        (p + d == 1 && pmax <= STACK as i32 && dmax <= STACK as i32).then_some(Tape(code))
    }

    #[inline]
    fn run(&self, v: &[f64; 5]) -> Dual2_64 {
        let mut ps = [0.0f64; STACK];
        let mut ds = [Dual2_64::from_re(0.0); STACK];
        let (mut p, mut d) = (0usize, 0usize);
        for ins in &self.0 {
            match *ins {
                Ins::PConst(c) => {
                    ps[p] = c;
                    p += 1;
                }
                Ins::PVar(i) => {
                    ps[p] = v[i];
                    p += 1;
                }
                Ins::PNeg => ps[p - 1] = -ps[p - 1],
                Ins::PAdd => {
                    p -= 1;
                    ps[p - 1] += ps[p];
                }
                Ins::PSub => {
                    p -= 1;
                    ps[p - 1] -= ps[p];
                }
                Ins::PMul => {
                    p -= 1;
                    ps[p - 1] *= ps[p];
                }
                Ins::PDiv => {
                    p -= 1;
                    ps[p - 1] /= ps[p];
                }
                Ins::PPowI(n) => ps[p - 1] = ps[p - 1].powi(n),
                Ins::PPow => {
                    p -= 1;
                    ps[p - 1] = pow_plain(ps[p - 1], ps[p]);
                }
                Ins::PFun(f) => ps[p - 1] = f(ps[p - 1]),
                Ins::DR => {
                    ds[d] = Dual2_64::new(v[0], 1.0, 0.0);
                    d += 1;
                }
                Ins::DNeg => ds[d - 1] = -ds[d - 1],
                Ins::DAdd => {
                    d -= 1;
                    ds[d - 1] += ds[d];
                }
                Ins::DSub => {
                    d -= 1;
                    ds[d - 1] -= ds[d];
                }
                Ins::DMul => {
                    d -= 1;
                    ds[d - 1] *= ds[d];
                }
                Ins::DDiv => {
                    d -= 1;
                    ds[d - 1] /= ds[d];
                }
                Ins::DSquare => ds[d - 1] = ds[d - 1] * ds[d - 1],
                Ins::DPowI(n) => ds[d - 1] = ds[d - 1].powi(n),
                Ins::DPow => {
                    d -= 1;
                    ds[d - 1] = pow(Jet(ds[d - 1]), Jet(ds[d])).0;
                }
                Ins::DFun(f) => ds[d - 1] = f(Jet(ds[d - 1])).0,
                Ins::DAddP => {
                    p -= 1;
                    ds[d - 1] += ps[p];
                }
                Ins::DSubP => {
                    p -= 1;
                    ds[d - 1] -= ps[p];
                }
                Ins::PSubD => {
                    p -= 1;
                    ds[d - 1] = -ds[d - 1] + ps[p];
                }
                Ins::DMulP => {
                    p -= 1;
                    ds[d - 1] *= ps[p];
                }
                Ins::DDivP => {
                    p -= 1;
                    ds[d - 1] *= ps[p].recip();
                }
                Ins::PDivD => {
                    p -= 1;
                    ds[d - 1] = ds[d - 1].recip() * ps[p];
                }
                Ins::DPowP => {
                    p -= 1;
                    ds[d - 1] = pow(Jet(ds[d - 1]), Jet(Dual2_64::from_re(ps[p]))).0;
                }
                Ins::PPowD => {
                    p -= 1;
                    ds[d - 1] = pow(Jet(Dual2_64::from_re(ps[p])), Jet(ds[d - 1])).0;
                }
            }
        }
        if d == 1 {
            ds[0]
        } else {
            Dual2_64::from_re(ps[0])
        }
    }
}

/// Post-order code of `n`: plain code for an R-independent subtree, dual code otherwise, with the
/// operand that is plain pushed on the plain stack. Operands are emitted left then right, so the
/// `PxD` forms (plain left operand) see the plain value pushed before the dual one.
fn emit(n: &Node, code: &mut Vec<Ins>) {
    if !n.r {
        emit_plain(n, code);
        return;
    }
    let bin = |a: &Node, b: &Node, code: &mut Vec<Ins>, dd: Ins, dp: Ins, pd: Ins| match (a.r, b.r)
    {
        (true, true) => {
            emit(a, code);
            emit(b, code);
            code.push(dd);
        }
        (true, false) => {
            emit(a, code);
            emit_plain(b, code);
            code.push(dp);
        }
        _ => {
            emit_plain(a, code);
            emit(b, code);
            code.push(pd);
        }
    };
    match &n.op {
        Op::Var(_) => code.push(Ins::DR),
        Op::Const(c) => code.push(Ins::PConst(*c)),
        Op::Neg(a) => {
            emit(a, code);
            code.push(Ins::DNeg);
        }
        Op::Add(a, b) => bin(a, b, code, Ins::DAdd, Ins::DAddP, Ins::DAddP),
        Op::Sub(a, b) => bin(a, b, code, Ins::DSub, Ins::DSubP, Ins::PSubD),
        Op::Mul(a, b) => bin(a, b, code, Ins::DMul, Ins::DMulP, Ins::DMulP),
        Op::Div(a, b) => bin(a, b, code, Ins::DDiv, Ins::DDivP, Ins::PDivD),
        Op::Pow(a, b) => bin(a, b, code, Ins::DPow, Ins::DPowP, Ins::PPowD),
        Op::PowI(a, k) => {
            emit(a, code);
            code.push(if *k == 2 {
                Ins::DSquare
            } else {
                Ins::DPowI(*k)
            });
        }
        Op::Fun(f, _, a) => {
            emit(a, code);
            code.push(Ins::DFun(*f));
        }
    }
}

fn emit_plain(n: &Node, code: &mut Vec<Ins>) {
    let bin = |a: &Node, b: &Node, code: &mut Vec<Ins>, ins: Ins| {
        emit_plain(a, code);
        emit_plain(b, code);
        code.push(ins);
    };
    match &n.op {
        Op::Const(c) => code.push(Ins::PConst(*c)),
        Op::Var(i) => code.push(Ins::PVar(*i)),
        Op::Neg(a) => {
            emit_plain(a, code);
            code.push(Ins::PNeg);
        }
        Op::Add(a, b) => bin(a, b, code, Ins::PAdd),
        Op::Sub(a, b) => bin(a, b, code, Ins::PSub),
        Op::Mul(a, b) => bin(a, b, code, Ins::PMul),
        Op::Div(a, b) => bin(a, b, code, Ins::PDiv),
        Op::Pow(a, b) => bin(a, b, code, Ins::PPow),
        Op::PowI(a, k) => {
            emit_plain(a, code);
            code.push(Ins::PPowI(*k));
        }
        Op::Fun(_, g, a) => {
            emit_plain(a, code);
            code.push(Ins::PFun(*g));
        }
    }
}

/// A recursive-descent reader of the checked token stream (precedence as in the module docs).
struct Reader<'t> {
    toks: &'t [(usize, Tok)],
    at: usize,
}

impl Reader<'_> {
    fn peek(&self) -> Option<&Tok> {
        self.toks.get(self.at).map(|t| &t.1)
    }
    fn next(&mut self) -> Option<Tok> {
        self.at += 1;
        self.toks.get(self.at - 1).map(|t| t.1.clone())
    }
    fn sum(&mut self) -> Option<Node> {
        let mut a = self.product()?;
        while let Some(Tok::Op(o @ ('+' | '-'))) = self.peek().cloned() {
            self.next();
            let b = self.product()?;
            a = if o == '+' {
                a.fold(b, Op::Add)
            } else {
                a.fold(b, Op::Sub)
            };
        }
        Some(a)
    }
    fn product(&mut self) -> Option<Node> {
        let mut a = self.signed()?;
        while let Some(Tok::Op(o @ ('*' | '/'))) = self.peek().cloned() {
            self.next();
            let b = self.signed()?;
            a = if o == '*' {
                a.fold(b, Op::Mul)
            } else {
                a.fold(b, Op::Div)
            };
        }
        Some(a)
    }
    fn signed(&mut self) -> Option<Node> {
        match self.peek() {
            Some(Tok::Op('-')) => {
                self.next();
                let a = self.signed()?;
                Some(Node::unary(Op::Neg, a))
            }
            Some(Tok::Op('+')) => {
                self.next();
                self.signed()
            }
            _ => self.power(),
        }
    }
    fn power(&mut self) -> Option<Node> {
        let base = self.atom()?;
        if self.peek() == Some(&Tok::Op('^')) {
            self.next();
            let e = self.signed()?;
            return Some(base.fold(e, Op::Pow));
        }
        Some(base)
    }
    fn atom(&mut self) -> Option<Node> {
        match self.next()? {
            Tok::Num(s) => Some(Node::leaf(Op::Const(s.parse().ok()?))),
            Tok::Name(n) => {
                if let Some(i) = VARIABLES.iter().position(|v| *v == n) {
                    return Some(Node::leaf(Op::Var(i)));
                }
                let c = match n.as_str() {
                    "pi" | "PI" | "π" => Some(std::f64::consts::PI),
                    "e" => Some(std::f64::consts::E),
                    _ => None,
                };
                if let Some(c) = c {
                    return Some(Node::leaf(Op::Const(c)));
                }
                let f = JetOps::make()
                    .into_iter()
                    .find(|o| o.repr() == n && o.has_unary())?
                    .unary()
                    .ok()?;
                let g = plain_fn(&n)?;
                if self.next()? != Tok::Open {
                    return None;
                }
                let a = self.sum()?;
                if self.next()? != Tok::Close {
                    return None;
                }
                let r = a.r;
                Some(
                    Node {
                        op: Op::Fun(f, g, Box::new(a)),
                        r,
                    }
                    .folded(),
                )
            }
            Tok::Open => {
                let a = self.sum()?;
                (self.next()? == Tok::Close).then_some(a)
            }
            _ => None,
        }
    }
}

/// The compiled tree of a [`diagnose`]d expression (None if the reader fails, which the
/// grammar check should rule out).
fn compile_tree(text: &str) -> Option<Node> {
    let toks = tokens(text).ok()?;
    let mut r = Reader { toks: &toks, at: 0 };
    let n = r.sum()?;
    (r.at == toks.len()).then_some(n)
}

// Decimal numbers with an optional exponent: 2, 0.5, .5, 2., 1e-3, 2E+1.
literal_matcher_from_pattern!(
    NumberMatcher,
    r"^(([0-9]+(\.[0-9]*)?|\.[0-9]+)([eE][+-]?[0-9]+)?)"
);

type JetExpr = FlatEx<Jet, JetOps, NumberMatcher>;

#[derive(Clone)]
pub struct UserPotential {
    text: String,
    expr: JetExpr,
    /// The index into `VARIABLES` of each of the expression's (sorted) variables.
    slots: Vec<usize>,
    /// The arguments of every `abs(...)`, as expressions of their own (for [`Self::kinks`]).
    abs_args: Vec<(String, JetExpr, Vec<usize>)>,
    /// The fast evaluator, when it reproduced exmex at the sample points.
    tree: Option<Tape>,
}

impl fmt::Debug for UserPotential {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "UserPotential({:?})", self.text)
    }
}

fn compile(text: &str, whole: &str) -> Result<(JetExpr, Vec<usize>), ModelError> {
    let syntax = |reason: String| ModelError::ExpressionSyntax {
        expr: whole.to_string(),
        reason,
    };
    let expr = JetExpr::parse(text).map_err(|e| {
        syntax(format!(
            "{e} (please report this expression: restube's own check let it through)"
        ))
    })?;
    let slots =
        expr.var_names()
            .iter()
            .map(|v| {
                VARIABLES.iter().position(|k| k == v).ok_or_else(|| {
                    ModelError::ExpressionVariable {
                        expr: whole.to_string(),
                        var: v.clone(),
                    }
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
    Ok((expr, slots))
}

fn eval_jet(expr: &JetExpr, slots: &[usize], vals: &[f64; 5]) -> Dual2_64 {
    let mut buf = [Jet::default(); 5];
    for (b, &s) in buf.iter_mut().zip(slots) {
        let x = Dual2_64::from_re(vals[s]);
        *b = Jet(if s == 0 { x.derivative() } else { x });
    }
    // Evaluation of a parsed, variable-checked expression fails only on arity mismatches, which
    // `slots` rules out; NaN then marks the value as unusable.
    expr.eval(&buf[..slots.len()])
        .map_or(Dual2_64::from_re(f64::NAN), |j| j.0)
}

/// The compiled tree gives exmex's f, f', f'' (to rounding: the two associate sums and products
/// differently) at sample points of a few tubes and amplitudes; NaN where exmex has NaN.
fn agrees_with_exmex(tree: &Tape, expr: &JetExpr, slots: &[usize]) -> bool {
    let close = |a: f64, b: f64| {
        (a.is_nan() && b.is_nan()) || a == b || (a - b).abs() <= 1e-9 * (a.abs() + b.abs())
    };
    for (ri, ro, alpha, mu) in [
        (1.0, 2.0, 1.3, 1.0),
        (0.5, 3.2, -0.7, 2.5),
        (2.0, 2.5, 10.0, 0.3),
    ] {
        for k in 0..=6 {
            let r: f64 = ri + (ro - ri) * f64::from(k) / 6.0;
            let vals = [r, ri, ro, alpha, mu];
            let (a, b) = (tree.run(&vals), eval_jet(expr, slots, &vals));
            if !(close(a.re, b.re) && close(a.v1, b.v1) && close(a.v2, b.v2)) {
                return false;
            }
        }
    }
    true
}

impl UserPotential {
    /// Parses `text`; errors name the problem (the token and its position).
    pub fn parse(text: &str) -> Result<Self, ModelError> {
        let spans = diagnose(text).map_err(|reason| ModelError::ExpressionSyntax {
            expr: text.to_string(),
            reason,
        })?;
        let (expr, slots) = compile(text, text)?;
        let abs_args = spans
            .abs_arguments
            .iter()
            .map(|arg| compile(arg, text).map(|(e, s)| (arg.clone(), e, s)))
            .collect::<Result<Vec<_>, _>>()?;
        let tree = compile_tree(text)
            .and_then(|t| Tape::new(&t))
            .filter(|t| agrees_with_exmex(t, &expr, &slots));
        Ok(UserPotential {
            text: text.to_string(),
            expr,
            slots,
            abs_args,
            tree,
        })
    }

    /// Whether the fast compiled evaluator is in use (it is whenever it reproduces exmex).
    pub fn is_compiled(&self) -> bool {
        self.tree.is_some()
    }

    pub fn text(&self) -> &str {
        &self.text
    }

    /// f, f', f'' at radius r.
    #[inline]
    pub fn eval(&self, tube: &Tube, alpha: f64, r: f64) -> PotentialValues {
        let vals = [r, tube.r_inner, tube.r_outer, alpha, tube.mu];
        let j = match &self.tree {
            Some(t) => t.run(&vals),
            None => eval_jet(&self.expr, &self.slots, &vals),
        };
        PotentialValues {
            f: j.re,
            df: j.v1,
            ddf: j.v2,
        }
    }

    /// The radii inside the wall (Ri < R < Ro) where the argument of an `abs(...)` changes sign
    /// at amplitude `alpha`, so that f is not twice differentiable there: (argument, R).
    pub fn kinks(&self, tube: &Tube, alpha: f64) -> Vec<(String, f64)> {
        let mut out = Vec::new();
        let n = 512;
        let at = |i: usize| tube.r_inner + tube.thickness() * i as f64 / n as f64;
        for (text, expr, slots) in &self.abs_args {
            let g = |r: f64| {
                eval_jet(
                    expr,
                    slots,
                    &[r, tube.r_inner, tube.r_outer, alpha, tube.mu],
                )
                .re
            };
            for i in 0..n {
                let (mut lo, mut hi) = (at(i), at(i + 1));
                if (g(lo) < 0.0) == (g(hi) < 0.0) {
                    continue;
                }
                for _ in 0..60 {
                    let mid = 0.5 * (lo + hi);
                    if (g(mid) < 0.0) == (g(lo) < 0.0) {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                let r = 0.5 * (lo + hi);
                let edge = 1e-9 * tube.thickness();
                if r > tube.r_inner + edge && r < tube.r_outer - edge {
                    out.push((text.clone(), r));
                }
            }
        }
        out
    }

    /// f(Ri) = f(Ro) = 0 to rounding, and f, f' finite through the wall.
    pub fn check_traction_free(&self, tube: &Tube, alpha: f64) -> Result<(), ModelError> {
        // Check at the requested amplitude and at alpha = 1, so that a potential that is not
        // traction-free is rejected even when asked about alpha = 0.
        for a in [alpha, 1.0] {
            let n = 64;
            let mut scale: f64 = 0.0;
            for i in 0..=n {
                let r = tube.r_inner + tube.thickness() * i as f64 / n as f64;
                let v = self.eval(tube, a, r);
                if !(v.f.is_finite() && v.df.is_finite() && v.ddf.is_finite()) {
                    return Err(ModelError::ExpressionNotFinite {
                        expr: self.text.clone(),
                        r,
                        what: format!("f = {}, f' = {}, f'' = {}", v.f, v.df, v.ddf),
                    });
                }
                scale = scale.max(v.f.abs()).max((v.df * tube.thickness()).abs());
            }
            let f_ri = self.eval(tube, a, tube.r_inner).f;
            let f_ro = self.eval(tube, a, tube.r_outer).f;
            let tol = 1e-10 * scale.max(f64::MIN_POSITIVE);
            if f_ri.abs() > tol || f_ro.abs() > tol {
                return Err(ModelError::NotTractionFree {
                    expr: self.text.clone(),
                    f_ri,
                    f_ro,
                });
            }
        }
        Ok(())
    }
}

/// What [`diagnose`] learnt of a well-formed expression.
#[derive(Debug, Default)]
pub struct Spans {
    /// The text inside each `abs(...)`.
    pub abs_arguments: Vec<String>,
}

#[derive(Debug, Clone, PartialEq)]
enum Tok {
    Num(String),
    Name(String),
    Op(char),
    Open,
    Close,
}

fn show(t: &Tok) -> String {
    match t {
        Tok::Num(s) | Tok::Name(s) => s.clone(),
        Tok::Op(c) => c.to_string(),
        Tok::Open => "(".into(),
        Tok::Close => ")".into(),
    }
}

fn tokens(text: &str) -> Result<Vec<(usize, Tok)>, String> {
    let chars: Vec<(usize, char)> = text.char_indices().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < chars.len() {
        let (pos, c) = chars[i];
        let col = text[..pos].chars().count() + 1;
        if c.is_whitespace() {
            i += 1;
        } else if c.is_ascii_digit() || c == '.' {
            let start = i;
            while i < chars.len() && (chars[i].1.is_ascii_digit() || chars[i].1 == '.') {
                i += 1;
            }
            // An exponent: e or E, an optional sign, digits.
            if i < chars.len() && matches!(chars[i].1, 'e' | 'E') {
                let mut j = i + 1;
                if j < chars.len() && matches!(chars[j].1, '+' | '-') {
                    j += 1;
                }
                if j < chars.len() && chars[j].1.is_ascii_digit() {
                    while j < chars.len() && chars[j].1.is_ascii_digit() {
                        j += 1;
                    }
                    i = j;
                }
            }
            let s: String = chars[start..i].iter().map(|c| c.1).collect();
            if s.parse::<f64>().is_err() || s.chars().filter(|&c| c == '.').count() > 1 || s == "."
            {
                return Err(format!(
                    "malformed number '{s}' at position {col} (numbers look like 2, 0.5, 1e-3)"
                ));
            }
            out.push((col, Tok::Num(s)));
        } else if c.is_alphabetic() || c == '_' {
            let start = i;
            while i < chars.len() && (chars[i].1.is_alphanumeric() || chars[i].1 == '_') {
                i += 1;
            }
            out.push((
                col,
                Tok::Name(chars[start..i].iter().map(|c| c.1).collect()),
            ));
        } else if "+-*/^".contains(c) {
            out.push((col, Tok::Op(c)));
            i += 1;
        } else if c == '(' {
            out.push((col, Tok::Open));
            i += 1;
        } else if c == ')' {
            out.push((col, Tok::Close));
            i += 1;
        } else {
            let hint = match c {
                '[' | ']' | '{' | '}' => " (use round parentheses)",
                ',' => " (functions take one argument; there is no min/max/atan2)",
                '|' => " (write abs(x) for |x|)",
                _ => "",
            };
            return Err(format!(
                "unexpected character '{c}' at position {col}{hint}"
            ));
        }
    }
    Ok(out)
}

/// One parenthesis level of [`diagnose`].
struct Level {
    /// Where its '(' is (0 for the whole expression), and the byte offset of its contents if it
    /// is the argument of `abs`.
    open: usize,
    abs_start: Option<usize>,
    /// A unary sign stands right before the group.
    unary_before: bool,
    /// The position of the last '^' at this level since the last other operator.
    power_at: Option<usize>,
}

/// Checks the expression against restube's grammar (module docs) and names the first problem
/// with its position, e.g. "unknown function 'sinh2' at position 5"; returns the arguments of
/// its `abs(...)` calls.
pub fn diagnose(text: &str) -> Result<Spans, String> {
    let toks = tokens(text)?;
    if toks.is_empty() {
        return Err("the expression is empty".into());
    }
    let functions = FUNCTIONS.join(", ");
    let byte_of = |col: usize| {
        text.char_indices()
            .nth(col - 1)
            .map_or(text.len(), |(b, _)| b)
    };
    let mut levels = vec![Level {
        open: 0,
        abs_start: None,
        unary_before: false,
        power_at: None,
    }];
    let mut spans = Spans::default();
    let mut want_operand = true;
    // A unary sign right before the current operand.
    let mut unary = false;
    for (k, (col, t)) in toks.iter().enumerate() {
        let col = *col;
        let next = toks.get(k + 1).map(|x| &x.1);
        let prev = k.checked_sub(1).map(|j| &toks[j].1);
        if want_operand {
            match t {
                Tok::Num(_) => want_operand = false,
                Tok::Name(n) if FUNCTIONS.contains(&n.as_str()) => {
                    if next != Some(&Tok::Open) {
                        return Err(format!("function '{n}' at position {col} needs its argument in parentheses: {n}(x)"));
                    }
                }
                Tok::Name(n) if next == Some(&Tok::Open) => {
                    return Err(format!("unknown function '{n}' at position {col} (functions: {functions})"));
                }
                Tok::Name(n) if VARIABLES.contains(&n.as_str()) || CONSTANTS.contains(&n.as_str()) => want_operand = false,
                Tok::Name(n) => {
                    return Err(format!(
                        "unknown variable '{n}' at position {col} (variables: {}; constants: pi, e; names are case-sensitive)",
                        VARIABLES.join(", ")
                    ))
                }
                Tok::Open => {
                    let is_abs = prev == Some(&Tok::Name("abs".into()));
                    levels.push(Level { open: col, abs_start: is_abs.then(|| byte_of(col) + 1), unary_before: unary, power_at: None });
                    unary = false;
                }
                Tok::Op('+' | '-') => {
                    if unary {
                        return Err(format!("two signs in a row at position {col}: write -(-x) if you mean it"));
                    }
                    unary = true;
                }
                Tok::Op(o) => {
                    return Err(if *o == '*' && prev == Some(&Tok::Op('*')) {
                        format!("'**' at position {} is not an operator: write powers as x^2", col - 1)
                    } else if k == 0 {
                        format!("the expression starts with the operator '{o}'")
                    } else {
                        format!("operator '{o}' at position {col} follows another operator or '(': an operand is missing")
                    });
                }
                Tok::Close => {
                    return Err(if prev == Some(&Tok::Open) {
                        format!("empty parentheses at position {}", col - 1)
                    } else {
                        format!("an operand is missing before ')' at position {col}")
                    });
                }
            }
            if !want_operand {
                if unary && next == Some(&Tok::Op('^')) {
                    let x = show(t);
                    return Err(format!(
                        "'-{x}^...' at position {col} is ambiguous: write -({x}^...) or (-{x})^..."
                    ));
                }
                unary = false;
            }
        } else {
            match t {
                Tok::Op(o) => {
                    let level = levels
                        .last_mut()
                        .expect("the outermost level is never popped");
                    if *o == '^' {
                        if let Some(p) = level.power_at {
                            return Err(format!(
                                "'a^b^c' at position {p} is ambiguous: write (a^b)^c or a^(b^c)"
                            ));
                        }
                        level.power_at = Some(col);
                    } else {
                        level.power_at = None;
                    }
                    want_operand = true;
                }
                Tok::Close => {
                    if levels.len() == 1 {
                        return Err(format!("unmatched ')' at position {col}"));
                    }
                    let level = levels.pop().expect("checked above");
                    if let Some(b) = level.abs_start {
                        spans
                            .abs_arguments
                            .push(text[b..byte_of(col)].trim().to_string());
                    }
                    if level.unary_before && next == Some(&Tok::Op('^')) {
                        return Err(format!(
                            "'-(...)^...' closing at position {col} is ambiguous: write -((...)^...) or (-(...))^..."
                        ));
                    }
                }
                _ => {
                    let (a, b) = (prev.map(show).unwrap_or_default(), show(t));
                    return Err(format!(
                        "missing operator between '{a}' and '{b}' at position {col} (write {a}*{b})"
                    ));
                }
            }
        }
    }
    if want_operand {
        return Err("the expression ends with an operator: an operand is missing".into());
    }
    if levels.len() > 1 {
        return Err(format!(
            "unclosed '(' at position {}",
            levels[levels.len() - 1].open
        ));
    }
    Ok(spans)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tube() -> Tube {
        Tube {
            r_inner: 1.0,
            r_outer: 2.0,
            mu: 1.0,
        }
    }

    #[test]
    fn derivatives_are_exact() {
        let p =
            UserPotential::parse("alpha*mu*R*(R-Ri)*(R-Ro)^2/Ri^3 + 1e-3*sin(pi*R)^2*0").unwrap();
        let r = 1.3;
        let v = p.eval(&tube(), 2.0, r);
        let f = |r: f64| 2.0 * r * (r - 1.0) * (r - 2.0) * (r - 2.0);
        assert!((v.f - f(r)).abs() < 1e-14);
        let h = 1e-5;
        assert!((v.df - (f(r + h) - f(r - h)) / (2.0 * h)).abs() < 1e-8);
        assert!((v.ddf - (f(r + h) - 2.0 * f(r) + f(r - h)) / (h * h)).abs() < 1e-4);
    }

    #[test]
    fn the_compiled_tree_is_used_for_ordinary_expressions() {
        for e in [
            "alpha*mu*R*log(R/Ri)*log(R/Ro)",
            "alpha*mu*R*(exp(R/Ri-1)-1)*(exp(R/Ro-1)-1)",
            "alpha*mu*R*(R-Ri)*abs(R-Ro)^2*2e0/pi",
        ] {
            assert!(UserPotential::parse(e).unwrap().is_compiled(), "{e}");
        }
    }

    #[test]
    fn precedence_is_the_usual_one() {
        let t = tube();
        let v = |s: &str| UserPotential::parse(s).unwrap().eval(&t, 1.0, 1.5).f;
        assert_eq!(v("8/4/2"), 1.0);
        assert_eq!(v("8-4-2"), 2.0);
        assert_eq!(v("2*3^2"), 18.0);
        assert_eq!(v("-R*2"), -3.0);
        assert_eq!(v("2^-1"), 0.5);
        assert_eq!(v("1-2+3"), 2.0);
        assert_eq!(v("(2^3)^2"), 64.0);
        assert!((v("e") - std::f64::consts::E).abs() < 1e-15);
        assert!((v("2.5E+1") - 25.0).abs() < 1e-15);
    }
}
