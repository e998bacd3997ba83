//! L-BFGS with a strong-Wolfe line search, with the semantics of the pre-merge PyTorch
//! optimiser PROX, POSA and SMPLify-X ship (`optimizers/lbfgs_ls.py`; settings in
//! `../shared/reference/prox-posa-anny.md` §1.5): one [`Lbfgs::step`] runs up to `max_iter`
//! iterations or `max_eval` evaluations, and the curvature history survives between steps
//! until the optimiser is rebuilt (PROX rebuilds it every stage).

/// Settings; [`LbfgsConfig::default`] is the reference's.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LbfgsConfig {
    pub lr: f64,
    pub max_iter: usize,
    pub max_eval: usize,
    pub history_size: usize,
    pub tolerance_grad: f64,
    pub tolerance_change: f64,
    /// Armijo and curvature constants of the strong Wolfe conditions.
    pub c1: f64,
    pub c2: f64,
    pub max_ls: usize,
}

impl Default for LbfgsConfig {
    fn default() -> Self {
        LbfgsConfig {
            lr: 1.0,
            max_iter: 30,
            max_eval: 30 * 5 / 4,
            history_size: 100,
            tolerance_grad: 1e-5,
            tolerance_change: 1e-9,
            c1: 1e-4,
            c2: 0.9,
            max_ls: 25,
        }
    }
}

/// What one [`Lbfgs::step`] did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepReport {
    /// Loss at the start of the step (before any move).
    pub initial_loss: f64,
    /// Loss at the returned point.
    pub loss: f64,
    pub iterations: usize,
    pub evaluations: usize,
    /// Largest gradient entry (absolute) at the returned point.
    pub grad_max_abs: f64,
}

/// The optimiser state: the point, its loss and gradient, and the curvature pairs.
#[derive(Debug, Clone)]
pub struct Lbfgs {
    pub config: LbfgsConfig,
    dirs_y: Vec<Vec<f64>>,
    steps_s: Vec<Vec<f64>>,
    direction: Vec<f64>,
    t: f64,
    h_diag: f64,
    prev_grad: Vec<f64>,
    n_iter: usize,
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn max_abs(a: &[f64]) -> f64 {
    a.iter().fold(0.0, |m, x| m.max(x.abs()))
}

/// Minimiser of the cubic through two points with values and slopes, clamped to `bounds`.
fn cubic_interpolate(
    (x1, f1, g1): (f64, f64, f64),
    (x2, f2, g2): (f64, f64, f64),
    bounds: Option<(f64, f64)>,
) -> f64 {
    let (lo, hi) = bounds.unwrap_or(if x1 <= x2 { (x1, x2) } else { (x2, x1) });
    let d1 = g1 + g2 - 3.0 * (f1 - f2) / (x1 - x2);
    let d2_sq = d1 * d1 - g1 * g2;
    if d2_sq >= 0.0 {
        let d2 = d2_sq.sqrt();
        let t = if x1 <= x2 {
            x2 - (x2 - x1) * ((g2 + d2 - d1) / (g2 - g1 + 2.0 * d2))
        } else {
            x1 - (x1 - x2) * ((g1 + d2 - d1) / (g1 - g2 + 2.0 * d2))
        };
        if t.is_finite() {
            t.clamp(lo, hi)
        } else {
            (lo + hi) / 2.0
        }
    } else {
        (lo + hi) / 2.0
    }
}

/// One end of a line-search bracket: step, loss, gradient, directional derivative.
#[derive(Clone)]
struct Probe {
    t: f64,
    f: f64,
    g: Vec<f64>,
    gtd: f64,
}

impl Lbfgs {
    pub fn new(config: LbfgsConfig) -> Lbfgs {
        Lbfgs {
            config,
            dirs_y: Vec::new(),
            steps_s: Vec::new(),
            direction: Vec::new(),
            t: 0.0,
            h_diag: 1.0,
            prev_grad: Vec::new(),
            n_iter: 0,
        }
    }

    /// Minimises from `x` (updated in place). `f(x, grad)` returns the loss and writes its
    /// gradient; a non-finite loss ends the step at the last finite point.
    pub fn step(
        &mut self,
        x: &mut [f64],
        f: &mut dyn FnMut(&[f64], &mut [f64]) -> f64,
    ) -> StepReport {
        let n = x.len();
        let cfg = self.config;
        let mut g = vec![0.0; n];
        let mut loss = f(x, &mut g);
        let mut evals = 1;
        let initial_loss = loss;
        let report = |loss, iterations, evaluations, g: &[f64]| StepReport {
            initial_loss,
            loss,
            iterations,
            evaluations,
            grad_max_abs: max_abs(g),
        };
        if !loss.is_finite() || max_abs(&g) <= cfg.tolerance_grad {
            return report(loss, 0, evals, &g);
        }
        let mut iters = 0;
        while iters < cfg.max_iter {
            iters += 1;
            self.n_iter += 1;
            if self.n_iter == 1 {
                self.direction = g.iter().map(|v| -v).collect();
                self.h_diag = 1.0;
                self.dirs_y.clear();
                self.steps_s.clear();
            } else {
                let y: Vec<f64> = g.iter().zip(&self.prev_grad).map(|(a, b)| a - b).collect();
                let s: Vec<f64> = self.direction.iter().map(|d| d * self.t).collect();
                let ys = dot(&y, &s);
                if ys > 1e-10 {
                    if self.dirs_y.len() == cfg.history_size {
                        self.dirs_y.remove(0);
                        self.steps_s.remove(0);
                    }
                    self.h_diag = ys / dot(&y, &y);
                    self.dirs_y.push(y);
                    self.steps_s.push(s);
                }
                // Two-loop recursion: direction = -H g.
                let m = self.dirs_y.len();
                let rho: Vec<f64> = (0..m)
                    .map(|i| 1.0 / dot(&self.dirs_y[i], &self.steps_s[i]))
                    .collect();
                let mut alpha = vec![0.0; m];
                let mut q: Vec<f64> = g.iter().map(|v| -v).collect();
                for i in (0..m).rev() {
                    alpha[i] = dot(&self.steps_s[i], &q) * rho[i];
                    for (qk, yk) in q.iter_mut().zip(&self.dirs_y[i]) {
                        *qk -= alpha[i] * yk;
                    }
                }
                for qk in q.iter_mut() {
                    *qk *= self.h_diag;
                }
                for i in 0..m {
                    let beta = dot(&self.dirs_y[i], &q) * rho[i];
                    for (qk, sk) in q.iter_mut().zip(&self.steps_s[i]) {
                        *qk += (alpha[i] - beta) * sk;
                    }
                }
                self.direction = q;
            }
            self.prev_grad.clone_from(&g);
            let prev_loss = loss;
            self.t = if self.n_iter == 1 {
                (1.0f64).min(1.0 / g.iter().map(|v| v.abs()).sum::<f64>()) * cfg.lr
            } else {
                cfg.lr
            };
            let gtd = dot(&g, &self.direction);
            if gtd > -cfg.tolerance_change {
                break;
            }
            let (probe, ls_evals) = self.strong_wolfe(x, f, loss, &g, gtd);
            evals += ls_evals;
            if !probe.f.is_finite() {
                break;
            }
            self.t = probe.t;
            for (xi, di) in x.iter_mut().zip(&self.direction) {
                *xi += self.t * di;
            }
            loss = probe.f;
            g = probe.g;
            if iters == cfg.max_iter || evals >= cfg.max_eval || max_abs(&g) <= cfg.tolerance_grad {
                break;
            }
            if max_abs(&self.direction) * self.t.abs() <= cfg.tolerance_change
                || (loss - prev_loss).abs() < cfg.tolerance_change
            {
                break;
            }
        }
        report(loss, iters, evals, &g)
    }

    /// The strong-Wolfe search along `self.direction` from `x` (minFunc's bracket and zoom).
    fn strong_wolfe(
        &self,
        x: &[f64],
        f: &mut dyn FnMut(&[f64], &mut [f64]) -> f64,
        f0: f64,
        g0: &[f64],
        gtd0: f64,
    ) -> (Probe, usize) {
        let cfg = self.config;
        let d = &self.direction;
        let d_norm = max_abs(d);
        let mut xt = vec![0.0; x.len()];
        let mut eval = |t: f64| -> Probe {
            for ((o, xi), di) in xt.iter_mut().zip(x).zip(d) {
                *o = xi + t * di;
            }
            let mut g = vec![0.0; x.len()];
            let fv = f(&xt, &mut g);
            let gtd = dot(&g, d);
            Probe { t, f: fv, g, gtd }
        };
        let mut new = eval(self.t);
        let mut evals = 1;
        let mut prev = Probe {
            t: 0.0,
            f: f0,
            g: g0.to_vec(),
            gtd: gtd0,
        };
        let mut ls_iter = 0;
        let mut done = false;
        let mut bracket: Vec<Probe>;
        loop {
            if !new.f.is_finite() {
                // Treat as too far: zoom between the last good point and here.
                bracket = vec![prev.clone(), new.clone()];
                break;
            }
            if new.f > f0 + cfg.c1 * new.t * gtd0 || (ls_iter > 1 && new.f >= prev.f) {
                bracket = vec![prev.clone(), new.clone()];
                break;
            }
            if new.gtd.abs() <= -cfg.c2 * gtd0 {
                bracket = vec![new.clone()];
                done = true;
                break;
            }
            if new.gtd >= 0.0 {
                bracket = vec![prev.clone(), new.clone()];
                break;
            }
            let min_step = new.t + 0.01 * (new.t - prev.t);
            let max_step = new.t * 10.0;
            let t = cubic_interpolate(
                (prev.t, prev.f, prev.gtd),
                (new.t, new.f, new.gtd),
                Some((min_step, max_step)),
            );
            prev = new;
            new = eval(t);
            evals += 1;
            ls_iter += 1;
            if ls_iter == cfg.max_ls {
                bracket = vec![
                    Probe {
                        t: 0.0,
                        f: f0,
                        g: g0.to_vec(),
                        gtd: gtd0,
                    },
                    new.clone(),
                ];
                break;
            }
        }
        // Zoom.
        let mut insuf_progress = false;
        let order = |b: &[Probe]| {
            if b[0].f <= b[b.len() - 1].f || !b[b.len() - 1].f.is_finite() {
                (0, 1)
            } else {
                (1, 0)
            }
        };
        let (mut lo, mut hi) = order(&bracket);
        while !done && ls_iter < cfg.max_ls && bracket.len() == 2 {
            if (bracket[1].t - bracket[0].t).abs() * d_norm < cfg.tolerance_change {
                break;
            }
            let mut t = if bracket[1].f.is_finite() {
                cubic_interpolate(
                    (bracket[0].t, bracket[0].f, bracket[0].gtd),
                    (bracket[1].t, bracket[1].f, bracket[1].gtd),
                    None,
                )
            } else {
                (bracket[0].t + bracket[1].t) / 2.0
            };
            let (bmin, bmax) = (
                bracket[0].t.min(bracket[1].t),
                bracket[0].t.max(bracket[1].t),
            );
            let eps = 0.1 * (bmax - bmin);
            if (bmax - t).min(t - bmin) < eps {
                if insuf_progress || t >= bmax || t <= bmin {
                    t = if (t - bmax).abs() < (t - bmin).abs() {
                        bmax - eps
                    } else {
                        bmin + eps
                    };
                    insuf_progress = false;
                } else {
                    insuf_progress = true;
                }
            } else {
                insuf_progress = false;
            }
            new = eval(t);
            evals += 1;
            ls_iter += 1;
            if !new.f.is_finite() || new.f > f0 + cfg.c1 * new.t * gtd0 || new.f >= bracket[lo].f {
                bracket[hi] = new.clone();
                (lo, hi) = order(&bracket);
            } else {
                if new.gtd.abs() <= -cfg.c2 * gtd0 {
                    done = true;
                } else if new.gtd * (bracket[hi].t - bracket[lo].t) >= 0.0 {
                    bracket[hi] = bracket[lo].clone();
                }
                bracket[lo] = new.clone();
            }
        }
        let best = if bracket.len() == 1 {
            bracket.swap_remove(0)
        } else {
            bracket.swap_remove(lo)
        };
        (best, evals)
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn rosenbrock(x: &[f64], g: &mut [f64]) -> f64 {
        let mut f = 0.0;
        g.iter_mut().for_each(|v| *v = 0.0);
        for i in 0..x.len() - 1 {
            let (a, b) = (x[i], x[i + 1]);
            f += 100.0 * (b - a * a).powi(2) + (1.0 - a).powi(2);
            g[i] += -400.0 * a * (b - a * a) - 2.0 * (1.0 - a);
            g[i + 1] += 200.0 * (b - a * a);
        }
        f
    }

    #[test]
    fn minimises_rosenbrock_and_satisfies_wolfe_steps() {
        let mut x = vec![-1.2, 1.0, -1.2, 1.0, 0.5, -0.3];
        let mut opt = Lbfgs::new(LbfgsConfig::default());
        let mut total_evals = 0;
        for _ in 0..30 {
            let r = opt.step(&mut x, &mut rosenbrock);
            total_evals += r.evaluations;
            assert!(
                r.loss <= r.initial_loss + 1e-12,
                "a step went uphill: {r:?}"
            );
        }
        let mut g = vec![0.0; x.len()];
        let f = rosenbrock(&x, &mut g);
        assert!(f < 1e-8, "f = {f}, x = {x:?}");
        assert!(total_evals < 400, "{total_evals} evaluations");
    }

    #[test]
    fn a_quadratic_converges_to_the_gradient_tolerance() {
        let diag = [1.0, 10.0, 100.0, 3.0];
        let mut f = |x: &[f64], g: &mut [f64]| -> f64 {
            let mut v = 0.0;
            for i in 0..4 {
                g[i] = diag[i] * (x[i] - 1.0);
                v += 0.5 * diag[i] * (x[i] - 1.0).powi(2);
            }
            v
        };
        let mut x = vec![0.0; 4];
        let r = Lbfgs::new(LbfgsConfig::default()).step(&mut x, &mut f);
        // Stops on tolerance_grad = 1e-5, as the reference.
        assert!(r.loss < 1e-8, "{r:?}");
        assert!(r.iterations <= 20, "{r:?}");
    }

    #[test]
    fn frozen_coordinates_with_zero_gradient_never_move() {
        let mut x = vec![-1.2, 1.0, 7.0];
        let mut f = |x: &[f64], g: &mut [f64]| -> f64 {
            let v = rosenbrock(&x[..2], &mut g[..2]);
            g[2] = 0.0;
            v
        };
        let mut opt = Lbfgs::new(LbfgsConfig::default());
        for _ in 0..5 {
            opt.step(&mut x, &mut f);
        }
        assert_eq!(x[2], 7.0);
    }

    #[test]
    fn a_non_finite_loss_stops_at_a_finite_point() {
        let mut f = |x: &[f64], g: &mut [f64]| -> f64 {
            g[0] = -1.0;
            if x[0] > 0.5 { f64::NAN } else { -x[0] }
        };
        let mut x = vec![0.0];
        let r = Lbfgs::new(LbfgsConfig::default()).step(&mut x, &mut f);
        assert!(x[0].is_finite() && x[0] <= 0.5, "{x:?} {r:?}");
        assert!(r.loss.is_finite());
    }
}
