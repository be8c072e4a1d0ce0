//! The engine's vector type and the small helpers around it (a leaf: it knows no other
//! module of the engine).

/// 3-vector of f64 (SI units).
pub type Vec3 = nalgebra::Vector3<f64>;

/// `[x, y, z, 0]`: a vector as one padded 4-wide row.
#[inline(always)]
pub(crate) fn pad(v: &Vec3) -> [f64; 4] {
    [v.x, v.y, v.z, 0.0]
}
