//! Air absorption's band gains: `e^(−c·d)` per band (Steam Audio's model), so the
//! highs of a far emitter fade first and a listener on top of it hears it whole.

use animaudio::scene::air::AirSettings;

#[test]
fn the_highs_fade_with_distance_as_the_coefficients_say() {
    let air = AirSettings::default();
    assert_eq!(air.gains(0.0), [1.0; 3]);
    assert_eq!(
        air.gains(-5.0),
        [1.0; 3],
        "behind the listener is distance 0"
    );
    for d in [1.0f64, 10.0, 100.0, 1000.0] {
        let g = air.gains(d);
        for (b, (&got, c)) in g.iter().zip(air.coefficients).enumerate() {
            let want = (-c * d).exp();
            assert!(
                (f64::from(got) - want).abs() <= 1e-6 * want,
                "{d} m band {b}: {got} vs {want}"
            );
        }
    }
    // At 100 m with the default coefficients: −0.17, −1.48 and −15.8 dB.
    let db: Vec<f64> = air
        .gains(100.0)
        .iter()
        .map(|&g| 20.0 * f64::from(g).log10())
        .collect();
    for (got, want) in db.iter().zip([-0.174, -1.477, -15.81]) {
        assert!((got - want).abs() < 0.01, "{db:?}");
    }
}
