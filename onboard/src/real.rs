//! The float abstraction that lets one formula serve two precisions.
//!
//! The flight controller computes in `f32` (the Cortex-M4F FPU is single precision); the
//! simulator computes the realized physics in `f64`. [`Real`] names the handful of operations
//! the channel model needs, implemented with `libm` for both, so each paper equation is written
//! once (in [`crate::channel`]) and instantiated twice. `libm` is used rather than `micromath`
//! because the channel model needs `atan2`, `exp` and `log10` to full precision (the mask
//! decision compares an SINR with a 5 dB threshold); `libm` is a port of musl's correctly
//! rounded-or-nearly routines (≤ 1 ulp), `micromath` trades accuracy (~1e-3) for speed.

use core::ops::{Add, Div, Mul, Neg, Sub};

/// A real number type with the operations the paper's equations use.
pub trait Real:
    Copy
    + PartialOrd
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    /// Converts from `f64` (rounding for `f32`).
    fn from_f64(v: f64) -> Self;
    /// Converts to `f64` (exact).
    fn to_f64(self) -> f64;
    /// Square root.
    fn sqrt(self) -> Self;
    /// e^self.
    fn exp(self) -> Self;
    /// log10(self).
    fn log10(self) -> Self;
    /// 10^self.
    fn exp10(self) -> Self;
    /// Four-quadrant arctangent of self / x, in radians.
    fn atan2(self, x: Self) -> Self;
    /// Absolute value.
    fn abs(self) -> Self;
    /// Whether the value is neither NaN nor infinite.
    fn is_finite(self) -> bool;
}

macro_rules! impl_real {
    ($t:ty, $sqrt:path, $exp:path, $log10:path, $exp10:path, $atan2:path, $fabs:path) => {
        impl Real for $t {
            #[inline]
            fn from_f64(v: f64) -> Self {
                v as $t
            }
            #[inline]
            fn to_f64(self) -> f64 {
                self as f64
            }
            #[inline]
            fn sqrt(self) -> Self {
                $sqrt(self)
            }
            #[inline]
            fn exp(self) -> Self {
                $exp(self)
            }
            #[inline]
            fn log10(self) -> Self {
                $log10(self)
            }
            #[inline]
            fn exp10(self) -> Self {
                $exp10(self)
            }
            #[inline]
            fn atan2(self, x: Self) -> Self {
                $atan2(self, x)
            }
            #[inline]
            fn abs(self) -> Self {
                $fabs(self)
            }
            #[inline]
            fn is_finite(self) -> bool {
                <$t>::is_finite(self)
            }
        }
    };
}

impl_real!(
    f32,
    libm::sqrtf,
    libm::expf,
    libm::log10f,
    libm::exp10f,
    libm::atan2f,
    libm::fabsf
);
impl_real!(
    f64,
    libm::sqrt,
    libm::exp,
    libm::log10,
    libm::exp10,
    libm::atan2,
    libm::fabs
);
