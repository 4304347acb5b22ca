//! One way to validate, for every phalanx crate: small checks that return
//! the value they accept, and an [`Invalid`] naming what they refuse.
//!
//! Each crate's error enum has the four variants of [`Invalid`], with the
//! same names, fields and messages, and takes it through `From`: both are
//! written once, by [`error_enum!`](crate::error_enum), so `?` turns a
//! failed check into that crate's error:
//!
//! ```
//! use phalanx_math::check;
//! fn gain(k: f64) -> phalanx_math::Result<f64> {
//!     Ok(check::positive("gain", k)? * 2.0)
//! }
//! assert_eq!(gain(1.5)?, 3.0);
//! assert!(matches!(gain(-1.0), Err(phalanx_math::Error::InvalidParameter { name: "gain", .. })));
//! # Ok::<(), phalanx_math::Error>(())
//! ```

use core::borrow::Borrow;

/// What a check refused. Every crate's error has these four variants.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Invalid {
    /// A value was NaN or infinite.
    NonFinite {
        /// Which input held it.
        what: &'static str,
        /// Its position in that input (0 for a single value).
        index: usize,
        /// The value.
        value: f64,
    },
    /// A setting outside the values it can take.
    InvalidParameter {
        /// Name of the setting.
        name: &'static str,
        /// The value given.
        value: f64,
        /// What it should have been.
        reason: &'static str,
    },
    /// An input of the wrong length.
    LengthMismatch {
        /// Which input.
        what: &'static str,
        /// Length it should have had.
        expected: usize,
        /// Length it had.
        got: usize,
    },
    /// A size asked for more than its cap: refused before anything is
    /// allocated.
    TooLarge {
        /// What would have been allocated.
        what: &'static str,
        /// The size asked for (saturated at `u128::MAX` when the product
        /// of its factors overflows).
        requested: u128,
        /// The largest size accepted.
        cap: usize,
    },
}

/// Declares a crate's error enum: the four variants of [`Invalid`] first,
/// with the same names, fields and messages in every crate, then the
/// crate's own, and `impl From<Invalid>` for it, so that `?` turns a
/// failed check into that error. The attributes before `enum` are the
/// caller's; the variants carry `thiserror` messages, so they must derive
/// `thiserror::Error`. An optional `wraps { Variant(SourceError), … }`
/// after the enum adds variants that carry another crate's error
/// unchanged (its message, and `From` for `?`).
///
/// ```
/// phalanx_math::error_enum! {
///     /// Everything that can go wrong here.
///     #[derive(Debug, thiserror::Error)]
///     pub enum Error {
///         /// A crate's own variant.
///         #[error("the gripper is closed")]
///         Closed,
///     }
///     wraps {
///         /// From reading a file.
///         Io(std::io::Error),
///     }
/// }
/// let e: Error = phalanx_math::check::positive("gain", -1.0).unwrap_err().into();
/// assert_eq!(e.to_string(), "gain = -1.0 is invalid: must be positive and finite");
/// let e: Error = std::io::Error::other("disk full").into();
/// assert_eq!(e.to_string(), "disk full");
/// # let _ = Error::Closed;
/// ```
#[macro_export]
macro_rules! error_enum {
    (
        $(#[$attr:meta])*
        $vis:vis enum $name:ident {
            $($own:tt)*
        }
        $(wraps {
            $($(#[$wattr:meta])* $wrap:ident($source:ty)),* $(,)?
        })?
    ) => {
        $(#[$attr])*
        $vis enum $name {
            /// A setting is outside the values it can take.
            #[error("{name} = {value:?} is invalid: {reason}")]
            InvalidParameter {
                /// Name of the setting.
                name: &'static str,
                /// The value given.
                value: f64,
                /// What it should have been.
                reason: &'static str,
            },
            /// A value was NaN or infinite.
            #[error("{what}[{index}] is not finite ({value:?})")]
            NonFinite {
                /// Which input held it.
                what: &'static str,
                /// Its position in that input (0 for a single value).
                index: usize,
                /// The value.
                value: f64,
            },
            /// An input of the wrong length.
            #[error("{what}: expected length {expected}, got {got}")]
            LengthMismatch {
                /// Which input.
                what: &'static str,
                /// Length it should have had.
                expected: usize,
                /// Length it had.
                got: usize,
            },
            /// A size asked for more than its cap; refused before allocating.
            #[error("{what}: {requested} requested, more than the cap of {cap}")]
            TooLarge {
                /// What would have been allocated.
                what: &'static str,
                /// The size asked for (saturated at `u128::MAX` when the
                /// product of its factors overflows).
                requested: u128,
                /// The largest size accepted.
                cap: usize,
            },
            $($own)*
            $($(
                $(#[$wattr])*
                // Not `transparent`: thiserror cannot bind it from inside
                // a macro_rules expansion. The message is the same, and
                // phalanx errors carry no source to forward.
                #[error("{0}")]
                $wrap($source),
            )*)?
        }

        $($(
            impl ::core::convert::From<$source> for $name {
                fn from(e: $source) -> Self {
                    Self::$wrap(e)
                }
            }
        )*)?

        impl ::core::convert::From<$crate::check::Invalid> for $name {
            fn from(e: $crate::check::Invalid) -> Self {
                use $crate::check::Invalid;
                match e {
                    Invalid::NonFinite { what, index, value } => {
                        Self::NonFinite { what, index, value }
                    }
                    Invalid::InvalidParameter { name, value, reason } => {
                        Self::InvalidParameter { name, value, reason }
                    }
                    Invalid::LengthMismatch { what, expected, got } => {
                        Self::LengthMismatch { what, expected, got }
                    }
                    Invalid::TooLarge { what, requested, cap } => {
                        Self::TooLarge { what, requested, cap }
                    }
                }
            }
        }
    };
}

/// `value` if it is finite.
///
/// # Errors
///
/// [`Invalid::NonFinite`] naming `what`.
pub fn finite(what: &'static str, value: f64) -> Result<f64, Invalid> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(Invalid::NonFinite {
            what,
            index: 0,
            value,
        })
    }
}

/// Whether every value is finite.
///
/// # Errors
///
/// [`Invalid::NonFinite`] naming `what` and the first bad value's index.
pub fn all_finite<V: Borrow<f64>>(
    what: &'static str,
    values: impl IntoIterator<Item = V>,
) -> Result<(), Invalid> {
    match values
        .into_iter()
        .map(|v| *v.borrow())
        .enumerate()
        .find(|(_, v)| !v.is_finite())
    {
        None => Ok(()),
        Some((index, value)) => Err(Invalid::NonFinite { what, index, value }),
    }
}

/// Largest magnitude accepted for a coordinate, a length, a bound of a
/// range or a model coefficient: anything a later step subtracts,
/// squares or sums. Far beyond any physical quantity in any unit, and
/// small enough that spans (2e100), squares (1e200) and sums of 10¹⁰
/// squares stay finite. See the rule in docs/reliability.md.
pub const MAX_MAGNITUDE: f64 = 1e100;

/// `value` if it is finite and within ±[`MAX_MAGNITUDE`].
///
/// ```
/// use phalanx_math::check;
/// assert_eq!(check::magnitude("bound", -3.0), Ok(-3.0));
/// assert!(check::magnitude("bound", 1e308).is_err()); // its span with -1e308 overflows
/// ```
///
/// # Errors
///
/// [`Invalid::NonFinite`] for NaN or ±inf; [`Invalid::InvalidParameter`]
/// naming the value beyond the bound.
pub fn magnitude(name: &'static str, value: f64) -> Result<f64, Invalid> {
    finite(name, value)?;
    if value.abs() <= MAX_MAGNITUDE {
        Ok(value)
    } else {
        Err(Invalid::InvalidParameter {
            name,
            value,
            reason: "beyond ±1e100: its spans, squares or sums would overflow",
        })
    }
}

/// Whether every value passes [`magnitude`].
///
/// # Errors
///
/// As [`magnitude`], for the first value that fails (a NaN names its
/// index).
pub fn all_magnitudes<V: Borrow<f64>>(
    what: &'static str,
    values: impl IntoIterator<Item = V>,
) -> Result<(), Invalid> {
    for (index, v) in values.into_iter().enumerate() {
        let value = *v.borrow();
        if !value.is_finite() {
            return Err(Invalid::NonFinite { what, index, value });
        }
        magnitude(what, value)?;
    }
    Ok(())
}

/// `value` if it is finite and above 0.
///
/// # Errors
///
/// [`Invalid::InvalidParameter`] naming the setting.
pub fn positive(name: &'static str, value: f64) -> Result<f64, Invalid> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(Invalid::InvalidParameter {
            name,
            value,
            reason: "must be positive and finite",
        })
    }
}

/// `value` if it is finite and not below 0.
///
/// # Errors
///
/// [`Invalid::InvalidParameter`] naming the setting.
pub fn non_negative(name: &'static str, value: f64) -> Result<f64, Invalid> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(Invalid::InvalidParameter {
            name,
            value,
            reason: "must be finite and not negative",
        })
    }
}

/// `value` if `lo <= value <= hi`.
///
/// # Errors
///
/// [`Invalid::InvalidParameter`] naming the setting (NaN included) with
/// `reason`.
pub fn in_range(
    name: &'static str,
    value: f64,
    (lo, hi): (f64, f64),
    reason: &'static str,
) -> Result<f64, Invalid> {
    if lo <= value && value <= hi {
        Ok(value)
    } else {
        Err(Invalid::InvalidParameter {
            name,
            value,
            reason,
        })
    }
}

/// `(lo, hi)` if both are finite, within ±[`MAX_MAGNITUDE`] (so that the
/// span `hi − lo` is finite) and `lo <= hi`.
///
/// # Errors
///
/// [`Invalid::InvalidParameter`] naming the range and its first bad end.
pub fn ordered(name: &'static str, (lo, hi): (f64, f64)) -> Result<(f64, f64), Invalid> {
    let bounded = |v: f64| v.abs() <= MAX_MAGNITUDE;
    if bounded(lo) && bounded(hi) && lo <= hi {
        Ok((lo, hi))
    } else {
        Err(Invalid::InvalidParameter {
            name,
            value: if lo.abs() <= MAX_MAGNITUDE { hi } else { lo },
            reason: "need finite lower <= upper within ±1e100",
        })
    }
}

/// Whether an input of length `got` has the `expected` length.
///
/// # Errors
///
/// [`Invalid::LengthMismatch`] naming `what`.
pub fn same_len(what: &'static str, expected: usize, got: usize) -> Result<(), Invalid> {
    if expected == got {
        Ok(())
    } else {
        Err(Invalid::LengthMismatch {
            what,
            expected,
            got,
        })
    }
}

/// The product of `factors` (the element count of a buffer about to be
/// allocated) if it is at most `cap`.
///
/// The product is taken in `u128` with saturation, so sizes whose product
/// overflows `usize` are refused rather than wrapped.
///
/// ```
/// use phalanx_math::check;
/// assert_eq!(check::size("grid", &[100, 100], 1 << 20), Ok(10_000));
/// assert!(check::size("grid", &[usize::MAX, 2], 1 << 20).is_err());
/// ```
///
/// # Errors
///
/// [`Invalid::TooLarge`] naming `what`, with the requested size.
pub fn size(what: &'static str, factors: &[usize], cap: usize) -> Result<usize, Invalid> {
    let requested = factors
        .iter()
        .fold(1u128, |n, &f| n.saturating_mul(f as u128));
    match usize::try_from(requested) {
        Ok(n) if n <= cap => Ok(n),
        _ => Err(Invalid::TooLarge {
            what,
            requested,
            cap,
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_check_accepts_and_names_what_it_refuses() {
        assert_eq!(finite("x", 1.0), Ok(1.0));
        assert!(matches!(
            finite("x", f64::NAN),
            Err(Invalid::NonFinite { what: "x", .. })
        ));
        assert_eq!(
            all_finite("q", [0.0, 1.0, f64::INFINITY, f64::NAN]),
            Err(Invalid::NonFinite {
                what: "q",
                index: 2,
                value: f64::INFINITY
            })
        );
        assert_eq!(positive("k", 2.0), Ok(2.0));
        for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert!(positive("k", bad).is_err(), "{bad}");
        }
        assert_eq!(non_negative("k", 0.0), Ok(0.0));
        assert!(non_negative("k", -1e-300).is_err());
        assert_eq!(in_range("r", 0.5, (0.0, 1.0), "in [0, 1]"), Ok(0.5));
        assert!(in_range("r", f64::NAN, (0.0, 1.0), "in [0, 1]").is_err());
        assert_eq!(ordered("l", (0.0, 0.0)), Ok((0.0, 0.0)));
        assert!(matches!(
            ordered("l", (f64::NEG_INFINITY, 1.0)),
            Err(Invalid::InvalidParameter { value, .. }) if value == f64::NEG_INFINITY
        ));
        assert!(ordered("l", (2.0, 1.0)).is_err());
        assert!(matches!(
            ordered("l", (-1e308, 1e308)),
            Err(Invalid::InvalidParameter { value, .. }) if value == -1e308
        ));
        assert_eq!(magnitude("m", -1e100), Ok(-1e100));
        for bad in [
            f64::from_bits(1e100f64.to_bits() + 1),
            1e101,
            -1e308,
            f64::MAX,
        ] {
            assert!(
                matches!(magnitude("m", bad), Err(Invalid::InvalidParameter { value, .. }) if value == bad),
                "{bad}"
            );
        }
        assert!(matches!(
            magnitude("m", f64::NAN),
            Err(Invalid::NonFinite { .. })
        ));
        assert_eq!(all_magnitudes("v", [1.0, -2.0]), Ok(()));
        assert!(matches!(
            all_magnitudes("v", [1.0, f64::NAN]),
            Err(Invalid::NonFinite { index: 1, .. })
        ));
        assert!(matches!(
            all_magnitudes("v", [1.0, 2.0, 1e200]),
            Err(Invalid::InvalidParameter { value, .. }) if value == 1e200
        ));
        assert_eq!(size("b", &[3, 4], 12), Ok(12));
        assert_eq!(size("b", &[], 1), Ok(1));
        assert_eq!(
            size("b", &[3, 5], 12),
            Err(Invalid::TooLarge {
                what: "b",
                requested: 15,
                cap: 12
            })
        );
        assert!(matches!(
            size("b", &[usize::MAX, usize::MAX, usize::MAX], usize::MAX),
            Err(Invalid::TooLarge {
                requested: u128::MAX,
                ..
            })
        ));
        assert_eq!(same_len("v", 3, 3), Ok(()));
        assert_eq!(
            same_len("v", 3, 2),
            Err(Invalid::LengthMismatch {
                what: "v",
                expected: 3,
                got: 2
            })
        );
    }
}
