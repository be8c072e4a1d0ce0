//! Multilinear interpolation on a rectilinear grid, and the leave-one-out estimate of its
//! error.
//!
//! **Interpolation**: a point inside the grid lies in one cell; along each axis of more than
//! one value it sits at fraction `t_a ∈ [0, 1]` between two values, and the answer is the
//! sum over the cell's corners of `∏_a (t_a or 1 − t_a)` times the corner's values. It is
//! exact at the nodes (one corner of weight 1) and for any function linear in each axis.
//!
//! **Leave-one-out along an axis**: a node interior along axis `a` is predicted by linear
//! interpolation between its two neighbours along `a`, every other coordinate fixed. Its
//! residual is the error of interpolating over twice the grid's spacing there. For a smooth
//! function the error of linear interpolation at fraction `t` of a step `h` is
//! `½·|f''|·h²·t(1 − t)`; the residual over `2h` at its middle is `½·|f''|·h²`, so the error
//! inside a cell is about `e_a·t_a(1 − t_a)` per axis, with `e_a` the RMS residual
//! ([`interpolation_error`]): zero at the nodes, `e_a/4` at a cell's middle.

use crate::study::Axis;

/// Relative distance to a node (of the axis's scale) within which a value is that node: far
/// above the rounding of a touchdown's speed, angles and tilt, far below any grid spacing.
pub const SNAP: f64 = 1e-9;

/// A point outside the grid.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{axis} = {} is outside the atlas's range [{lo}, {hi}]{tolerance}", short(*value))]
pub struct OutOfRange {
    /// The axis.
    pub axis: String,
    /// The value asked for.
    pub value: f64,
    /// The axis's first value.
    pub lo: f64,
    /// Its last value.
    pub hi: f64,
    /// The tolerance beyond the range, said in words (empty if none).
    pub tolerance: String,
}

/// `x` with at most six decimals, trailing zeros dropped (for messages).
fn short(x: f64) -> String {
    let s = format!("{x:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.into() }
}

/// Where a point lies: the corners of its cell with their weights, and its fraction along
/// each axis.
#[derive(Clone, Debug, PartialEq)]
pub struct Cell {
    /// Grid node and weight of each corner of non-zero weight, in a fixed order.
    pub corners: Vec<(usize, f64)>,
    /// Fraction `t_a` along each axis (0 on an axis of one value).
    pub fraction: Vec<f64>,
}

impl Cell {
    /// The corner of largest weight (the first of equals).
    pub fn nearest(&self) -> usize {
        let mut best = self.corners[0];
        for &c in &self.corners[1..] {
            if c.1 > best.1 {
                best = c;
            }
        }
        best.0
    }
}

/// Number of nodes of the grid.
pub fn node_count(axes: &[Axis]) -> usize {
    axes.iter().map(|a| a.values.len()).product()
}

/// Node index from a value index per axis (the last axis varying fastest).
pub fn node_index(axes: &[Axis], index: &[usize]) -> usize {
    axes.iter()
        .zip(index)
        .fold(0, |acc, (a, &i)| acc * a.values.len() + i)
}

/// Value index per axis of node `node`.
pub fn node_indices(axes: &[Axis], node: usize) -> Vec<usize> {
    let mut rest = node;
    let mut index = vec![0; axes.len()];
    for (a, axis) in axes.iter().enumerate().rev() {
        index[a] = rest % axis.values.len();
        rest /= axis.values.len();
    }
    index
}

/// Locates `point` (one value per axis). A value within `tolerance[a]` outside an axis's
/// range is answered at the range's edge; further out is an [`OutOfRange`] naming the axis.
/// A value within rounding ([`SNAP`] of the axis's scale) of a node is that node, so that a
/// touchdown built from a node's values finds the node itself.
pub fn locate(axes: &[Axis], point: &[f64], tolerance: &[f64]) -> Result<Cell, OutOfRange> {
    let mut lower = Vec::with_capacity(axes.len());
    let mut fraction = Vec::with_capacity(axes.len());
    for (a, axis) in axes.iter().enumerate() {
        let v = &axis.values;
        let (lo, hi) = (v[0], v[v.len() - 1]);
        let scale = SNAP * (1.0 + lo.abs().max(hi.abs()));
        let given = tolerance.get(a).copied().unwrap_or(0.0);
        let tol = given + scale;
        let mut x = point[a];
        if !(x.is_finite() && x >= lo - tol && x <= hi + tol) {
            return Err(OutOfRange {
                axis: axis.name.clone(),
                value: x,
                lo,
                hi,
                tolerance: if given > 0.0 {
                    format!(" (give or take {given})")
                } else {
                    String::new()
                },
            });
        }
        x = x.clamp(lo, hi);
        if let Some(&node) = v.iter().find(|&&u| (x - u).abs() <= scale) {
            x = node;
        }
        if v.len() == 1 {
            lower.push(0);
            fraction.push(0.0);
            continue;
        }
        // The segment [v[i], v[i+1]] holding x; a node itself starts its segment (t = 0),
        // except the last, which ends the last one (t = 1).
        let i = v.partition_point(|&u| u <= x).clamp(1, v.len() - 1) - 1;
        let t = ((x - v[i]) / (v[i + 1] - v[i])).clamp(0.0, 1.0);
        lower.push(i);
        fraction.push(t);
    }
    let varying: Vec<usize> = (0..axes.len())
        .filter(|&a| axes[a].values.len() > 1)
        .collect();
    let mut corners = Vec::with_capacity(1 << varying.len());
    for mask in 0..(1usize << varying.len()) {
        let mut index = lower.clone();
        let mut w = 1.0;
        for (bit, &a) in varying.iter().enumerate() {
            if mask >> bit & 1 == 1 {
                index[a] += 1;
                w *= fraction[a];
            } else {
                w *= 1.0 - fraction[a];
            }
        }
        if w != 0.0 {
            corners.push((node_index(axes, &index), w));
        }
    }
    Ok(Cell { corners, fraction })
}

/// `Σ_corners w · values(node)` into `out` (cleared first), in the cell's corner order.
pub fn interpolate<'a>(cell: &Cell, values: &dyn Fn(usize) -> &'a [f64], out: &mut Vec<f64>) {
    out.clear();
    let (first, w0) = cell.corners[0];
    out.extend(values(first).iter().map(|v| w0 * v));
    for &(node, w) in &cell.corners[1..] {
        for (o, v) in out.iter_mut().zip(values(node)) {
            *o += w * v;
        }
    }
}

/// The leave-one-out prediction of interior node `node` along axis `a` from its two
/// neighbours (linear in the axis's value), or `None` if the node is on the axis's edge.
pub fn loo_along<'a>(
    axes: &[Axis],
    node: usize,
    a: usize,
    values: &dyn Fn(usize) -> &'a [f64],
) -> Option<Vec<f64>> {
    let v = &axes[a].values;
    let mut index = node_indices(axes, node);
    let i = index[a];
    if i == 0 || i + 1 >= v.len() {
        return None;
    }
    let t = (v[i] - v[i - 1]) / (v[i + 1] - v[i - 1]);
    index[a] = i - 1;
    let below = values(node_index(axes, &index));
    index[a] = i + 1;
    let above = values(node_index(axes, &index));
    Some(
        below
            .iter()
            .zip(above)
            .map(|(b, u)| (1.0 - t) * b + t * u)
            .collect(),
    )
}

/// Per axis, the RMS over the nodes interior along it of the leave-one-out residual of each
/// value (`NaN` on an axis with no interior node: unmeasured).
pub fn interpolation_error<'a>(
    axes: &[Axis],
    values: &dyn Fn(usize) -> &'a [f64],
    len: usize,
) -> Vec<Vec<f64>> {
    (0..axes.len())
        .map(|a| {
            let mut sum = vec![0.0; len];
            let mut n = 0usize;
            for node in 0..node_count(axes) {
                if let Some(p) = loo_along(axes, node, a, values) {
                    for ((s, p), v) in sum.iter_mut().zip(&p).zip(values(node)) {
                        *s += (p - v) * (p - v);
                    }
                    n += 1;
                }
            }
            if n == 0 {
                vec![f64::NAN; len]
            } else {
                sum.iter().map(|s| (s / n as f64).sqrt()).collect()
            }
        })
        .collect()
}

/// The interpolation error inside `cell` from the per-axis errors: `Σ_a e_a·t_a(1 − t_a)`
/// (see the module docs); an unmeasured axis counts as zero where the point is on a node of
/// it and makes the error unknown (`NaN`) elsewhere.
pub fn error_at(cell: &Cell, per_axis: &[Vec<f64>], out: &mut Vec<f64>) {
    out.clear();
    let len = per_axis.first().map_or(0, Vec::len);
    out.resize(len, 0.0);
    for (a, e) in per_axis.iter().enumerate() {
        let t = cell.fraction[a];
        let k = t * (1.0 - t);
        if k == 0.0 {
            continue;
        }
        for (o, e) in out.iter_mut().zip(e) {
            *o += e * k;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn axes() -> Vec<Axis> {
        vec![
            Axis {
                name: "x".into(),
                values: vec![1.0, 1.5, 3.0],
            },
            Axis {
                name: "y".into(),
                values: vec![0.0],
            },
            Axis {
                name: "z".into(),
                values: vec![0.0, 15.0, 30.0, 60.0],
            },
        ]
    }

    fn table(axes: &[Axis], f: impl Fn(&[f64]) -> f64) -> Vec<Vec<f64>> {
        (0..node_count(axes))
            .map(|n| vec![f(&crate::study::node_point(axes, n))])
            .collect()
    }

    #[test]
    fn multilinear_functions_are_interpolated_exactly() {
        let axes = axes();
        let f = |p: &[f64]| 1.0 + 2.0 * p[0] - 0.5 * p[2] + 0.25 * p[0] * p[2];
        let t = table(&axes, f);
        let mut out = Vec::new();
        for &(x, z) in &[
            (1.2, 7.0),
            (2.9, 59.0),
            (1.5, 40.0),
            (3.0, 60.0),
            (1.0, 0.0),
        ] {
            let cell = locate(&axes, &[x, 0.0, z], &[]).unwrap();
            interpolate(&cell, &|n| &t[n], &mut out);
            let want = f(&[x, 0.0, z]);
            assert!(
                (out[0] - want).abs() <= 1e-12 * want.abs(),
                "{x} {z}: {} vs {want}",
                out[0]
            );
        }
    }

    #[test]
    fn a_node_returns_its_own_values_bit_for_bit() {
        let axes = axes();
        let t = table(&axes, |p| (p[0] * 1.234_567).sin() + p[2].sqrt());
        let mut out = Vec::new();
        for n in 0..node_count(&axes) {
            let p = crate::study::node_point(&axes, n);
            let cell = locate(&axes, &p, &[]).unwrap();
            assert_eq!(cell.corners, vec![(n, 1.0)]);
            interpolate(&cell, &|k| &t[k], &mut out);
            assert_eq!(out[0].to_bits(), t[n][0].to_bits());
        }
    }

    #[test]
    fn points_outside_name_the_axis_and_its_range() {
        let axes = axes();
        let e = locate(&axes, &[3.5, 0.0, 10.0], &[]).unwrap_err();
        assert_eq!(e.axis, "x");
        assert!(e.to_string().contains("[1, 3]"), "{e}");
        assert_eq!(locate(&axes, &[2.0, 0.1, 10.0], &[]).unwrap_err().axis, "y");
        assert!(locate(&axes, &[2.0, 0.1, 10.0], &[0.0, 0.5, 0.0]).is_ok());
        assert!(locate(&axes, &[f64::NAN, 0.0, 10.0], &[]).is_err());
    }

    #[test]
    fn leave_one_out_measures_the_curvature() {
        // f = z²: linear interpolation over 2h at the middle errs by h² (f'' = 2, ½·2·h²·... ).
        let axes = vec![Axis {
            name: "z".into(),
            values: vec![0.0, 1.0, 2.0, 3.0],
        }];
        let t = table(&axes, |p| p[0] * p[0]);
        let e = interpolation_error(&axes, &|n| &t[n], 1);
        assert!((e[0][0] - 1.0).abs() < 1e-12, "{e:?}");
        // In a cell's middle the model's error is e/4 = 0.25, the true error of z² there.
        let cell = locate(&axes, &[1.5], &[]).unwrap();
        let mut err = Vec::new();
        error_at(&cell, &e, &mut err);
        let mut out = Vec::new();
        interpolate(&cell, &|n| &t[n], &mut out);
        assert!((err[0] - (out[0] - 2.25)).abs() < 1e-12, "{err:?} {out:?}");
        // An axis with no interior node is unmeasured.
        let two = vec![Axis {
            name: "s".into(),
            values: vec![1.0, 2.0],
        }];
        let t = table(&two, |p| p[0]);
        assert!(interpolation_error(&two, &|n| &t[n], 1)[0][0].is_nan());
    }
}
