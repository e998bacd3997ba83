//! The robust penalties of SMPLify-X and PROX (`misc_utils.GMoF`), each with its derivative.

/// Geman-McClure, scaled: `ρ² r² / (r² + ρ²)` and its derivative in `r`.
#[inline]
pub fn gmof(r: f64, rho: f64) -> (f64, f64) {
    let (r2, p2) = (r * r, rho * rho);
    let den = r2 + p2;
    (p2 * r2 / den, 2.0 * p2 * p2 * r / (den * den))
}

/// Geman-McClure, unscaled (PROX's contact term): `r² / (r² + ρ²)` and its derivative.
#[inline]
pub fn gmof_unscaled(r: f64, rho: f64) -> (f64, f64) {
    let (r2, p2) = (r * r, rho * rho);
    let den = r2 + p2;
    (r2 / den, 2.0 * p2 * r / (den * den))
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn derivatives_match_central_differences() {
        for &rho in &[0.05, 1.0, 100.0] {
            for &r in &[-3.0 * rho, -0.2 * rho, 0.0, 0.7 * rho, 5.0 * rho] {
                let h = 1e-6 * rho;
                for f in [gmof, gmof_unscaled] {
                    let fd = (f(r + h, rho).0 - f(r - h, rho).0) / (2.0 * h);
                    let d = f(r, rho).1;
                    assert!(
                        (fd - d).abs() <= 1e-6 * (1.0 + d.abs()),
                        "{r} {rho}: {fd} vs {d}"
                    );
                }
            }
        }
        // Saturation: the scaled form tends to ρ², the unscaled to 1.
        assert!((gmof(1e6, 2.0).0 - 4.0).abs() < 1e-6);
        assert!((gmof_unscaled(1e6, 2.0).0 - 1.0).abs() < 1e-9);
    }
}
