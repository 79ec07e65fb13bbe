//! Nelder–Mead simplex minimiser (spec §8.5 settings: 1, 2, 0.5, 0.5).

/// Minimise `f` from `x0` with initial `steps`; stops after `max_iter` iterations or when the
/// relative spread of simplex values falls below `tol`.
pub fn nelder_mead(
    f: &dyn Fn(&[f64]) -> f64,
    x0: &[f64],
    steps: &[f64],
    max_iter: usize,
    tol: f64,
) -> Vec<f64> {
    let n = x0.len();
    // (value, point), kept sorted by value; the trial points live in their own buffers and
    // are swapped in, so an iteration allocates nothing (the lip fit runs this hundreds of
    // times a video frame).
    let mut simplex: Vec<(f64, Vec<f64>)> = Vec::with_capacity(n + 1);
    simplex.push((f(x0), x0.to_vec()));
    for i in 0..n {
        let mut p = x0.to_vec();
        p[i] += steps[i];
        simplex.push((f(&p), p));
    }
    let mut centroid = vec![0.0; n];
    let (mut xr, mut xe, mut xc) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let along = |centroid: &[f64], worst: &[f64], k: f64, out: &mut Vec<f64>| {
        for ((o, c), w) in out.iter_mut().zip(centroid).zip(worst) {
            *o = c + k * (w - c);
        }
    };
    for _ in 0..max_iter {
        simplex.sort_by(|a, b| a.0.total_cmp(&b.0));
        let (v0, vn) = (simplex[0].0, simplex[n].0);
        let spread = (vn - v0).abs() / (v0.abs() + vn.abs() + 1e-300);
        if spread < tol {
            break;
        }
        centroid.iter_mut().for_each(|c| *c = 0.0);
        for (_, p) in &simplex[..n] {
            for (c, v) in centroid.iter_mut().zip(p) {
                *c += v / n as f64;
            }
        }
        along(&centroid, &simplex[n].1, -1.0, &mut xr);
        let fr = f(&xr);
        if fr < v0 {
            along(&centroid, &simplex[n].1, -2.0, &mut xe);
            let fe = f(&xe);
            if fe < fr {
                std::mem::swap(&mut simplex[n].1, &mut xe);
                simplex[n].0 = fe;
            } else {
                std::mem::swap(&mut simplex[n].1, &mut xr);
                simplex[n].0 = fr;
            }
        } else if fr < simplex[n - 1].0 {
            std::mem::swap(&mut simplex[n].1, &mut xr);
            simplex[n].0 = fr;
        } else {
            let k = if fr < vn { -0.5 } else { 0.5 };
            along(&centroid, &simplex[n].1, k, &mut xc);
            let fc = f(&xc);
            if fc < vn.min(fr) {
                std::mem::swap(&mut simplex[n].1, &mut xc);
                simplex[n].0 = fc;
            } else {
                let (head, tail) = simplex.split_at_mut(1);
                let best = &head[0].1;
                for (v, p) in tail.iter_mut() {
                    for (x, b) in p.iter_mut().zip(best) {
                        *x = b + 0.5 * (*x - b);
                    }
                    *v = f(p);
                }
            }
        }
    }
    let mut best = 0;
    for i in 1..=n {
        if simplex[i].0 < simplex[best].0 {
            best = i;
        }
    }
    simplex.swap_remove(best).1
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn minimises_the_rosenbrock_function() {
        let f = |x: &[f64]| (1.0 - x[0]).powi(2) + 100.0 * (x[1] - x[0] * x[0]).powi(2);
        let x = nelder_mead(&f, &[-1.2, 1.0], &[0.5, 0.5], 5000, 1e-16);
        assert!(
            (x[0] - 1.0).abs() < 1e-3 && (x[1] - 1.0).abs() < 1e-3,
            "{x:?}"
        );
    }
}
