//! Hostile inputs for property tests, shared by every phalanx crate, and
//! the few helpers their tests and benchmarks share ([`free_port`],
//! [`dh_eq1_matrix`]).
//!
//! A broken sensor or a hand-edited file sends NaN, infinities, values near
//! `f64::MAX`, subnormals and zeros far more often than a uniform float
//! strategy would draw them. [`hostile_f64`] draws them often, mixed with
//! ordinary values, so that a property such as "error or finite" or
//! "finite and within limits" meets every class in a few hundred cases.
//!
//! ```
//! use proptest::prelude::*;
//! use proptest::strategy::ValueTree;
//! use proptest::test_runner::TestRunner;
//! let mut runner = TestRunner::deterministic();
//! let drawn: Vec<f64> = (0..200)
//!     .map(|_| phalanx_testkit::hostile_f64().new_tree(&mut runner).unwrap().current())
//!     .collect();
//! assert!(drawn.iter().any(|x| x.is_nan()));
//! assert!(drawn.iter().any(|x| x.is_finite() && x.abs() < 10.0));
//! ```

use nalgebra::Matrix4;
use proptest::prelude::*;

#[cfg(all(feature = "tls", unix))]
pub mod tls;

/// A TCP port on 127.0.0.1 that was free a moment ago, for a test's
/// server (another process may take it before the test binds it again).
///
/// # Panics
///
/// When the system has no loopback port to give.
#[allow(clippy::unwrap_used)]
pub fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// Writes `text` to a new file at `path` that only its owner may read
/// (mode 0600), as secret and token files must be; an old file there is
/// replaced.
///
/// # Panics
///
/// When the file cannot be written.
#[cfg(unix)]
#[allow(clippy::unwrap_used)]
pub fn private_file(path: &std::path::Path, text: &str) {
    use std::io::Write;
    use std::os::unix::fs::OpenOptionsExt;
    let _ = std::fs::remove_file(path);
    let mut f = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .mode(0o600)
        .open(path)
        .unwrap();
    f.write_all(text.as_bytes()).unwrap();
}

/// Eq. (1) of the extra-fingers paper (standard DH,
/// `Rot_z(θ)·Trans_z(d)·Trans_x(a)·Rot_x(α)`) written out entry by entry:
/// the plain floor that tests and benchmarks hold the chains to.
///
/// ```
/// let m = phalanx_testkit::dh_eq1_matrix(0.1, 0.0, 0.0, std::f64::consts::FRAC_PI_2);
/// assert!((m[(1, 3)] - 0.1).abs() < 1e-15 && m[(0, 3)].abs() < 1e-15);
/// ```
// Inlined into the benchmarks' floors, as their own copy was.
#[inline]
#[rustfmt::skip]
pub fn dh_eq1_matrix(a: f64, alpha: f64, d: f64, theta: f64) -> Matrix4<f64> {
    let (st, ct) = theta.sin_cos();
    let (sa, ca) = alpha.sin_cos();
    Matrix4::new(
        ct, -st * ca, st * sa, a * ct,
        st, ct * ca, -ct * sa, a * st,
        0.0, sa, ca, d,
        0.0, 0.0, 0.0, 1.0,
    )
}

/// Values that break naive numeric code, each drawn on its own.
pub const SPECIAL: [f64; 16] = [
    f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
    f64::MAX,
    f64::MIN,
    1e308,
    -1e308,
    1e154,
    f64::MIN_POSITIVE,
    -f64::MIN_POSITIVE,
    5e-324,
    -5e-324,
    1e-310,
    0.0,
    -0.0,
    1.0,
];

/// A float that is one of [`SPECIAL`] about half the time, and otherwise
/// any bit pattern or an ordinary value of moderate size.
pub fn hostile_f64() -> impl Strategy<Value = f64> + Clone {
    prop_oneof![
        4 => proptest::sample::select(SPECIAL.to_vec()),
        2 => proptest::num::f64::ANY,
        3 => -1e3..1e3f64,
    ]
}

/// A float in `range` most of the time, hostile otherwise: for inputs that
/// are usually sane (sensor readings, angles) but sometimes not.
pub fn mostly(range: core::ops::Range<f64>) -> impl Strategy<Value = f64> + Clone {
    prop_oneof![3 => range, 1 => hostile_f64()]
}

/// A vector of `len` hostile floats.
pub fn hostile_vec(
    len: impl Into<proptest::collection::SizeRange>,
) -> impl Strategy<Value = Vec<f64>> {
    proptest::collection::vec(hostile_f64(), len)
}

/// Whether `x` is finite and inside `[lo, hi]`: the property every
/// actuator-facing output must hold.
pub fn within(x: f64, (lo, hi): (f64, f64)) -> bool {
    x.is_finite() && lo <= x && x <= hi
}
