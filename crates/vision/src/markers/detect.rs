//! Finding markers by colour (spec §7.2–§7.3): chroma, the skin test, blobs, and labelling
//! the blobs of a first frame against a rest layout.

use super::Point;
use crate::video::Frame;

/// BT.601 full-range chroma of a pixel (spec §7.2's conversion).
pub(super) fn chroma(f: &Frame, conv: &crate::colour::YuvToRgb, x: usize, y: usize) -> (f64, f64) {
    let [r, g, b] = f.rgb(conv, x, y).map(|c| c as f64);
    (
        128.0 - 0.168_736 * r - 0.331_264 * g + 0.5 * b,
        128.0 + 0.5 * r - 0.418_688 * g - 0.081_312 * b,
    )
}

/// The stream's own (Cb, Cr) at a sub-pixel luma position, bilinear from the 4:2:0 planes
/// (H.264's default siting: co-sited horizontally, between rows vertically).
pub(super) fn raw_chroma(f: &Frame, x: f64, y: f64) -> (f64, f64) {
    let cw = f.cw();
    let ch = f.height.div_ceil(2);
    let gx = (x / 2.0).clamp(0.0, (cw - 1) as f64);
    let gy = ((y - 0.5) / 2.0).clamp(0.0, (ch - 1) as f64);
    let (x0, y0) = (gx.floor() as usize, gy.floor() as usize);
    let (x1, y1) = ((x0 + 1).min(cw - 1), (y0 + 1).min(ch - 1));
    let (fx, fy) = (gx - x0 as f64, gy - y0 as f64);
    let bl = |p: &[u8]| {
        let a = p[y0 * cw + x0] as f64 * (1.0 - fx) + p[y0 * cw + x1] as f64 * fx;
        let b = p[y1 * cw + x0] as f64 * (1.0 - fx) + p[y1 * cw + x1] as f64 * fx;
        a * (1.0 - fy) + b * fy
    };
    (bl(&f.u), bl(&f.v))
}

/// Skin (Chai & Ngan, spec §7.2): 77 ≤ Cb ≤ 127 and 133 ≤ Cr ≤ 173.
pub(super) fn is_skin((cb, cr): (f64, f64)) -> bool {
    (77.0..=127.0).contains(&cb) && (133.0..=173.0).contains(&cr)
}

/// Blobs of a marker colour in a frame: connected pixels within τ of `reference` chroma,
/// their centroids, largest first. Blobs over 1/400 of the picture are not markers (a blue
/// backdrop, a shirt) and are left out.
pub fn find_blobs(
    f: &Frame,
    reference: (f64, f64),
    tau: f64,
    min_pixels: usize,
) -> Vec<(f64, f64)> {
    let max_pixels = (f.width * f.height / 400).max(min_pixels + 1);
    let conv = f.colour.converter();
    let (w, h) = (f.width, f.height);
    let mut hit = vec![false; w * h];
    for y in 0..h {
        for x in 0..w {
            let c = chroma(f, &conv, x, y);
            hit[y * w + x] = !is_skin(c) && (c.0 - reference.0).hypot(c.1 - reference.1) < tau;
        }
    }
    let mut seen = vec![false; w * h];
    let mut blobs = Vec::new();
    let mut stack = Vec::new();
    for start in 0..w * h {
        if !hit[start] || seen[start] {
            continue;
        }
        let (mut sx, mut sy, mut n) = (0.0, 0.0, 0usize);
        stack.push(start);
        seen[start] = true;
        while let Some(k) = stack.pop() {
            let (x, y) = (k % w, k / w);
            sx += x as f64;
            sy += y as f64;
            n += 1;
            let neighbours = [
                (x > 0).then(|| k - 1),
                (x + 1 < w).then(|| k + 1),
                (y > 0).then(|| k - w),
                (y + 1 < h).then(|| k + w),
            ];
            for q in neighbours.into_iter().flatten() {
                if hit[q] && !seen[q] {
                    seen[q] = true;
                    stack.push(q);
                }
            }
        }
        if n >= min_pixels && n <= max_pixels {
            blobs.push((n, (sx / n as f64, sy / n as f64)));
        }
    }
    blobs.sort_by_key(|b| std::cmp::Reverse(b.0));
    blobs.into_iter().map(|b| b.1).collect()
}

/// Label detected blobs against an expected layout (any frame of reference): both clouds
/// normalised (centroid, RMS radius), then nearest-neighbour assignment refined by a
/// similarity fit a few times (ICP). Returns, per layout marker, the blob it got.
pub fn label(blobs: &[(f64, f64)], layout: &[(f64, f64)]) -> Vec<Option<(f64, f64)>> {
    let norm = |pts: &[(f64, f64)]| {
        let n = pts.len().max(1) as f64;
        let c = (
            pts.iter().map(|p| p.0).sum::<f64>() / n,
            pts.iter().map(|p| p.1).sum::<f64>() / n,
        );
        let r = (pts
            .iter()
            .map(|p| (p.0 - c.0).powi(2) + (p.1 - c.1).powi(2))
            .sum::<f64>()
            / n)
            .sqrt()
            .max(1e-9);
        (c, r)
    };
    let (cb, rb) = norm(blobs);
    let (cl, rl) = norm(layout);
    // Layout → image: p' = s·R·(p − cl) + cb, starting with scale only.
    let (mut s, mut ang, mut t) = (rb / rl, 0.0f64, cb);
    let mut assign = vec![None; layout.len()];
    for _ in 0..8 {
        let map = |p: &(f64, f64)| {
            let (sn, cs) = ang.sin_cos();
            let (x, y) = (p.0 - cl.0, p.1 - cl.1);
            (t.0 + s * (cs * x - sn * y), t.1 + s * (sn * x + cs * y))
        };
        // Mutual nearest neighbours.
        let mapped: Vec<(f64, f64)> = layout.iter().map(map).collect();
        let d = |a: (f64, f64), b: (f64, f64)| (a.0 - b.0).hypot(a.1 - b.1);
        for (i, m) in mapped.iter().enumerate() {
            let best =
                (0..blobs.len()).min_by(|&a, &b| d(*m, blobs[a]).total_cmp(&d(*m, blobs[b])));
            assign[i] = best.filter(|&b| {
                (0..mapped.len())
                    .min_by(|&x, &y| d(mapped[x], blobs[b]).total_cmp(&d(mapped[y], blobs[b])))
                    == Some(i)
            });
        }
        // Similarity fit (Umeyama in 2D) on the pairs.
        let pairs: Vec<((f64, f64), (f64, f64))> = assign
            .iter()
            .enumerate()
            .filter_map(|(i, a)| a.map(|b| (layout[i], blobs[b])))
            .collect();
        if pairs.len() < 3 {
            break;
        }
        let (ss, a2, tt) = similarity(&pairs);
        // Re-express as centred on cl.
        s = ss;
        ang = a2;
        let (sn, cs) = ang.sin_cos();
        t = (
            tt.0 + s * (cs * cl.0 - sn * cl.1),
            tt.1 + s * (sn * cl.0 + cs * cl.1),
        );
    }
    assign.into_iter().map(|a| a.map(|b| blobs[b])).collect()
}

/// Least-squares similarity q ≈ s·R(θ)·p + t for pairs (p, q); returns (s, θ, t).
pub fn similarity(pairs: &[(Point, Point)]) -> (f64, f64, Point) {
    let n = pairs.len() as f64;
    let (mut px, mut py, mut qx, mut qy) = (0.0, 0.0, 0.0, 0.0);
    for ((a, b), (c, d)) in pairs {
        px += a;
        py += b;
        qx += c;
        qy += d;
    }
    let (px, py, qx, qy) = (px / n, py / n, qx / n, qy / n);
    let (mut sxx, mut sxy, mut var) = (0.0, 0.0, 0.0);
    for ((a, b), (c, d)) in pairs {
        let (x, y, u, v) = (a - px, b - py, c - qx, d - qy);
        sxx += x * u + y * v;
        sxy += x * v - y * u;
        var += x * x + y * y;
    }
    let theta = sxy.atan2(sxx);
    let s = (sxx * sxx + sxy * sxy).sqrt() / var.max(1e-12);
    let (sn, cs) = theta.sin_cos();
    let t = (qx - s * (cs * px - sn * py), qy - s * (sn * px + cs * py));
    (s, theta, t)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_similarity_is_recovered() {
        let p = [(0.0, 0.0), (1.0, 0.0), (0.0, 2.0), (3.0, 1.0)];
        let (s, th, t) = (1.7f64, 0.3f64, (5.0, -2.0));
        let (sn, cs) = th.sin_cos();
        let pairs: Vec<_> = p
            .iter()
            .map(|&(x, y)| {
                (
                    (x, y),
                    (t.0 + s * (cs * x - sn * y), t.1 + s * (sn * x + cs * y)),
                )
            })
            .collect();
        let (s2, th2, t2) = similarity(&pairs);
        assert!((s2 - s).abs() < 1e-9 && (th2 - th).abs() < 1e-9);
        assert!((t2.0 - t.0).abs() < 1e-9 && (t2.1 - t.1).abs() < 1e-9);
    }

    #[test]
    fn labelling_survives_a_shuffle_a_rotation_and_a_scale() {
        let layout: Vec<(f64, f64)> = (0..43)
            .map(|k| {
                let a = k as f64 * 2.4;
                ((k as f64).sqrt() * a.cos(), (k as f64).sqrt() * a.sin())
            })
            .collect();
        let (s, th) = (40.0f64, 0.1f64);
        let (sn, cs) = th.sin_cos();
        let moved: Vec<(f64, f64)> = layout
            .iter()
            .map(|&(x, y)| (300.0 + s * (cs * x - sn * y), 200.0 + s * (sn * x + cs * y)))
            .collect();
        let mut shuffled = moved.clone();
        shuffled.reverse();
        shuffled.swap(3, 17);
        let got = label(&shuffled, &layout);
        for (k, g) in got.iter().enumerate() {
            let g = g.expect("every marker labelled");
            assert!(
                (g.0 - moved[k].0).hypot(g.1 - moved[k].1) < 1e-6,
                "marker {k}"
            );
        }
    }
}
