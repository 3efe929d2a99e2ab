use super::program::{neighbours, PairLaw};

#[test]
fn correlated_law_keeps_power_constant_for_its_rho() {
    for rho in [0.0, 0.3, 0.87, 1.0] {
        let law = PairLaw::Correlated(rho);
        for i in 0..=20 {
            let (a, b) = law.gains(f64::from(i) / 20.0);
            let p = a * a + b * b + 2.0 * a * b * rho;
            assert!((p - 1.0).abs() < 1e-12, "ρ {rho}: power {p}");
        }
    }
    assert_eq!(PairLaw::Correlated(1.0).gains(0.25), (0.75, 0.25));
}

#[test]
fn neighbours_clamp_outside_the_keys() {
    let keys = [1000.0, 2000.0, 4000.0];
    assert_eq!(neighbours(keys.iter().copied(), 500.0), (0, 0, 0.0));
    assert_eq!(neighbours(keys.iter().copied(), 3000.0), (1, 2, 0.5));
    assert_eq!(neighbours(keys.iter().copied(), 9000.0), (2, 2, 0.0));
    assert_eq!(neighbours(keys.iter().copied(), 1000.0), (0, 1, 0.0));
}
