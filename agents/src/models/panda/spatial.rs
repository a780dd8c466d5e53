//! Spatial (6-D) motion and force vectors and rigid-body inertias, all in base-frame coordinates
//! about the base origin (Featherstone, "Rigid Body Dynamics Algorithms", ch. 2), split into
//! 3-vectors so every product is a handful of fixed-size operations.

use nalgebra::{Matrix3, Vector3};

/// Spatial motion: angular velocity `w` (rad/s) and the velocity `v` (m/s) of the body point
/// that coincides with the base origin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Motion {
    pub w: Vector3<f64>,
    pub v: Vector3<f64>,
}

/// Spatial force: moment `n` about the base origin (N m) and force `f` (N).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Force {
    pub n: Vector3<f64>,
    pub f: Vector3<f64>,
}

impl Motion {
    pub const ZERO: Motion = Motion {
        w: Vector3::new(0.0, 0.0, 0.0),
        v: Vector3::new(0.0, 0.0, 0.0),
    };

    /// Motion cross product `self x m` (the time derivative of `m` fixed on a body moving at `self`).
    #[inline]
    pub fn cross_motion(&self, m: &Motion) -> Motion {
        Motion {
            w: self.w.cross(&m.w),
            v: self.w.cross(&m.v) + self.v.cross(&m.w),
        }
    }

    /// Force cross product `self x* f`.
    #[inline]
    pub fn cross_force(&self, f: &Force) -> Force {
        Force {
            n: self.w.cross(&f.n) + self.v.cross(&f.f),
            f: self.w.cross(&f.f),
        }
    }

    /// Power pairing `m . f` (W).
    #[inline]
    pub fn dot(&self, f: &Force) -> f64 {
        self.w.dot(&f.n) + self.v.dot(&f.f)
    }

    #[inline]
    pub fn scaled_add(&self, other: &Motion, k: f64) -> Motion {
        Motion {
            w: self.w + other.w * k,
            v: self.v + other.v * k,
        }
    }
}

impl core::ops::Add for Force {
    type Output = Force;
    #[inline]
    fn add(self, o: Force) -> Force {
        Force {
            n: self.n + o.n,
            f: self.f + o.f,
        }
    }
}

/// Rigid-body inertia about the base origin: mass `m` (kg), first moment `h = m c` (kg m) and
/// rotational inertia `io` about the base origin (kg m^2). Ten numbers; sums of bodies are sums.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpatialInertia {
    pub m: f64,
    pub h: Vector3<f64>,
    pub io: Matrix3<f64>,
}

impl SpatialInertia {
    pub const ZERO: SpatialInertia = SpatialInertia {
        m: 0.0,
        h: Vector3::new(0.0, 0.0, 0.0),
        io: Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    };

    /// Momentum `I m`: `(io w + h x v, m v - h x w)`.
    #[inline]
    pub fn apply(&self, m: &Motion) -> Force {
        Force {
            n: self.io * m.w + self.h.cross(&m.v),
            f: m.v * self.m - self.h.cross(&m.w),
        }
    }

    #[inline]
    pub fn add_assign(&mut self, o: &SpatialInertia) {
        self.m += o.m;
        self.h += o.h;
        self.io += o.io;
    }
}

/// Time derivative of a [`SpatialInertia`] as the body moves (mass is constant).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpatialInertiaRate {
    pub h_dot: Vector3<f64>,
    pub io_dot: Matrix3<f64>,
}

impl SpatialInertiaRate {
    pub const ZERO: SpatialInertiaRate = SpatialInertiaRate {
        h_dot: Vector3::new(0.0, 0.0, 0.0),
        io_dot: Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    };

    /// `(dI/dt) m = (io_dot w + h_dot x v, -h_dot x w)`.
    #[inline]
    pub fn apply(&self, m: &Motion) -> Force {
        Force {
            n: self.io_dot * m.w + self.h_dot.cross(&m.v),
            f: -self.h_dot.cross(&m.w),
        }
    }

    #[inline]
    pub fn add_assign(&mut self, o: &SpatialInertiaRate) {
        self.h_dot += o.h_dot;
        self.io_dot += o.io_dot;
    }
}
