//! The dust cloud as RViz / Foxglove 3-D markers (`visualization_msgs/MarkerArray`), drawn in
//! the surface frame about the touchdown point, from a prediction and its histogram at peak
//! count. The histogram has heights only, no horizontal positions, so each band is drawn as a
//! disc as wide as the lander's disc, its opacity the band's share of the busiest band: a
//! picture of how high the dust goes and where most of it is, not of its lateral spread.

use super::msgs::{
    ColorRgba, DustPrediction, Header, HeightHistogram, Marker, MarkerArray, Point, Pose,
    Quaternion, Vector3,
};

/// Namespace of the height bands (one CYLINDER each, ids from 0).
pub const NS_BANDS: &str = "dust_bands";
/// Namespace of the cloud top at peak count (a thin CYLINDER, id 0) and its label (id 1).
pub const NS_CLOUD_TOP: &str = "dust_cloud_top";

fn marker(header: &Header, ns: &str, id: i32, kind: i32) -> Marker {
    Marker {
        header: header.clone(),
        ns: ns.into(),
        id,
        type_: kind,
        action: Marker::ADD,
        pose: Pose {
            position: Point::default(),
            orientation: Quaternion {
                x: 0.0,
                y: 0.0,
                z: 0.0,
                w: 1.0,
            },
        },
        frame_locked: false,
        ..Marker::default()
    }
}

/// The markers of one answer: a DELETEALL (so no band of an earlier answer lingers), one disc
/// per non-empty band (sand-coloured, opacity ∝ count, at most 0.8), the cloud top at peak as
/// a thin red disc twice as wide, and a label above it (cloud top with its σ when known, the
/// peak count, the source).
pub fn cloud_markers(p: &DustPrediction, h: &HeightHistogram, disc_diameter_m: f64) -> MarkerArray {
    let mut out = vec![Marker {
        header: p.header.clone(),
        action: Marker::DELETEALL,
        ..Marker::default()
    }];
    let busiest = h.counts.iter().copied().max().unwrap_or(0).max(1) as f32;
    for (i, (&n, w)) in h.counts.iter().zip(h.bin_edges_m.windows(2)).enumerate() {
        if n == 0 {
            continue;
        }
        let mut m = marker(&p.header, NS_BANDS, i as i32, Marker::CYLINDER);
        m.pose.position.z = 0.5 * (w[0] + w[1]);
        m.scale = Vector3 {
            x: disc_diameter_m,
            y: disc_diameter_m,
            z: (w[1] - w[0]).max(1e-4),
        };
        m.color = ColorRgba {
            r: 0.76,
            g: 0.70,
            b: 0.50,
            a: 0.8 * n as f32 / busiest,
        };
        out.push(m);
    }
    let top = p.cloud_top_at_peak_m;
    if top.is_finite() {
        let mut m = marker(&p.header, NS_CLOUD_TOP, 0, Marker::CYLINDER);
        m.pose.position.z = top;
        m.scale = Vector3 {
            x: 2.0 * disc_diameter_m,
            y: 2.0 * disc_diameter_m,
            z: 0.002,
        };
        m.color = ColorRgba {
            r: 0.9,
            g: 0.2,
            b: 0.1,
            a: 0.6,
        };
        out.push(m);
        let mut t = marker(&p.header, NS_CLOUD_TOP, 1, Marker::TEXT_VIEW_FACING);
        t.pose.position.z = top + 0.02;
        t.scale.z = 0.02;
        t.color = ColorRgba {
            r: 1.0,
            g: 1.0,
            b: 1.0,
            a: 1.0,
        };
        let sigma = p.cloud_top_at_peak_m_stddev;
        let source = if p.source == DustPrediction::SOURCE_ATLAS {
            "atlas"
        } else {
            "DEM"
        };
        t.text = if sigma.is_finite() {
            format!(
                "cloud top {:.0} ± {:.0} mm, {} grains ({source})",
                top * 1e3,
                sigma * 1e3,
                p.peak_levitated_count
            )
        } else {
            format!(
                "cloud top {:.0} mm, {} grains ({source})",
                top * 1e3,
                p.peak_levitated_count
            )
        };
        out.push(t);
    }
    MarkerArray { markers: out }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bands_follow_the_histogram_and_the_label_the_cloud_top() {
        let p = DustPrediction {
            cloud_top_at_peak_m: 0.073,
            cloud_top_at_peak_m_stddev: 0.010,
            peak_levitated_count: 1754,
            source: DustPrediction::SOURCE_ATLAS,
            ..DustPrediction::default()
        };
        let h = HeightHistogram {
            bin_edges_m: vec![0.0, 0.01, 0.02, 0.03],
            counts: vec![100, 0, 25],
            ..HeightHistogram::default()
        };
        let m = cloud_markers(&p, &h, 0.15).markers;
        assert_eq!(m[0].action, Marker::DELETEALL);
        let bands: Vec<_> = m.iter().filter(|m| m.ns == NS_BANDS).collect();
        assert_eq!(bands.len(), 2, "the empty band is not drawn");
        assert_eq!((bands[0].id, bands[1].id), (0, 2));
        assert!((bands[1].pose.position.z - 0.025).abs() < 1e-12);
        assert!((bands[0].color.a - 0.8).abs() < 1e-6 && (bands[1].color.a - 0.2).abs() < 1e-6);
        let label = m
            .iter()
            .find(|m| m.type_ == Marker::TEXT_VIEW_FACING)
            .unwrap();
        assert_eq!(label.text, "cloud top 73 ± 10 mm, 1754 grains (atlas)");
    }
}
