//! The explicit integrators' spring pass for a network on a regular grid (a plank,
//! a rope bridge): the springs along the length and across the width as whole
//! arrays of unit-stride neighbour differences, so that the loops vectorise with no
//! gathers or scattered adds. Joints that slip, and any spring that is not a
//! neighbour link, stay in the network's short per-spring pass.
//!
//! Slots: the masses keep their order (mass `x·ny + y` is column x, row y) between
//! `ny` ground slots on either side, whose displacement and velocity stay 0.0. A
//! spring along the length joins slots `q` and `q + ny` (the grounded end springs
//! join a mass and a ground slot), a spring across joins `q` and `q + 1`; a place
//! with no spring has k = c = 0, a broken spring becomes one.

use super::SpringSpec;

/// Where a network's masses sit on a regular grid (a hint for the fast spring pass;
/// any spring may still join any two masses).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Grid {
    /// Columns (masses along the length).
    pub nx: usize,
    /// Rows (masses across the width); mass `x·ny + y` is column x, row y.
    pub ny: usize,
}

/// Where a spring's force is computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Place {
    /// In the network's per-spring pass.
    Line,
    /// Along the length, joining slots q and q + ny.
    Along(usize),
    /// Across the width, joining slots q and q + 1.
    Across(usize),
}

/// One direction's springs: stiffness, dashpot and breaking elongation per place.
#[derive(Debug, Clone, Default)]
struct Links {
    k: Vec<f64>,
    c: Vec<f64>,
    /// Elongation at which it breaks (m); infinite for none or never.
    break_at: Vec<f64>,
    taken: Vec<bool>,
    /// Each place's force at the last pass (scratch).
    f: Vec<f64>,
}

impl Links {
    fn new(places: usize) -> Self {
        Self {
            k: vec![0.0; places],
            c: vec![0.0; places],
            break_at: vec![f64::INFINITY; places],
            taken: vec![false; places],
            f: vec![0.0; places],
        }
    }

    fn take(&mut self, q: usize, s: &SpringSpec) -> bool {
        if q >= self.taken.len() || self.taken[q] {
            return false;
        }
        self.taken[q] = true;
        self.k[q] = s.k;
        self.c[q] = s.c;
        self.break_at[q] = s.strain_limit * s.length_m;
        true
    }

    fn cut(&mut self, q: usize) {
        self.k[q] = 0.0;
        self.c[q] = 0.0;
        self.break_at[q] = f64::INFINITY;
    }

    /// Forces of the springs joining slots q and q + d into `f`, and whether any of
    /// them is past its breaking elongation. The loop is element-wise (no
    /// reduction but the flag), so vectorising it keeps every bit.
    #[inline(always)]
    fn forces(&mut self, u: &[f64], v: &[f64], d: usize) -> bool {
        let m = self.f.len();
        let (ua, ub) = (&u[..m], &u[d..d + m]);
        let (va, vb) = (&v[..m], &v[d..d + m]);
        let (k, c, limit, f) = (
            &self.k[..m],
            &self.c[..m],
            &self.break_at[..m],
            &mut self.f[..m],
        );
        let mut any = false;
        for q in 0..m {
            let e = ua[q] - ub[q];
            f[q] = k[q] * e + c[q] * (va[q] - vb[q]);
            any |= e.abs() > limit[q];
        }
        any
    }
}

/// The grid's springs as arrays over slots.
#[derive(Debug, Clone, Default)]
pub(super) struct Lattice {
    ny: usize,
    /// Slots: the masses and both ends' ground slots.
    len: usize,
    along: Links,
    across: Links,
    /// Whether any spring runs across (a one-row grid skips that pass).
    any_across: bool,
}

impl Lattice {
    /// The lattice of `grid` for `springs`, and where each spring goes (the first
    /// spring without friction at a neighbour place takes it; a second at the same
    /// place, a joint with friction or any other link goes to the per-spring pass).
    /// `None` when the grid does not hold the `n` masses.
    pub(super) fn new(grid: Grid, springs: &[SpringSpec], n: usize) -> Option<(Self, Vec<Place>)> {
        let Grid { nx, ny } = grid;
        if nx == 0 || ny == 0 || nx.checked_mul(ny) != Some(n) {
            return None;
        }
        let len = n + 2 * ny;
        let mut along = Links::new(len - ny);
        let mut across = Links::new(len - 1);
        let mut places = Vec::with_capacity(springs.len());
        for s in springs {
            let place = match s.b {
                _ if s.friction.is_some() => Place::Line,
                Some(b) => {
                    let (lo, hi) = (s.a.min(b), s.a.max(b));
                    if hi - lo == ny && along.take(lo + ny, s) {
                        Place::Along(lo + ny)
                    } else if hi - lo == 1 && lo % ny != ny - 1 && across.take(lo + ny, s) {
                        Place::Across(lo + ny)
                    } else {
                        Place::Line
                    }
                }
                None => {
                    // Column 0's ground slot is before it, the last column's after it.
                    let x = s.a / ny;
                    if x == 0 && along.take(s.a, s) {
                        Place::Along(s.a)
                    } else if x == nx - 1 && along.take(s.a + ny, s) {
                        Place::Along(s.a + ny)
                    } else {
                        Place::Line
                    }
                }
            };
            places.push(place);
        }
        let any_across = across.taken.iter().any(|&t| t);
        Some((
            Self {
                ny,
                len,
                along,
                across,
                any_across,
            },
            places,
        ))
    }

    /// Slots before the first mass (the ground slots of column −1).
    pub(super) fn base(&self) -> usize {
        self.ny
    }

    /// Slots in all.
    pub(super) fn len(&self) -> usize {
        self.len
    }

    /// Remove a broken spring.
    pub(super) fn cut(&mut self, place: Place) {
        match place {
            Place::Along(q) => self.along.cut(q),
            Place::Across(q) => self.across.cut(q),
            Place::Line => {}
        }
    }

    /// `acc = force − air·v + along + across` on every mass slot (the ground slots'
    /// are left as they are: nothing reads them); whether a spring is past its
    /// breaking elongation.
    /// Each mass sums in this order: its external and air force, then (the force of
    /// the spring before it − the one after it) along, then the same across.
    #[inline(always)]
    pub(super) fn accelerations(
        &mut self,
        u: &[f64],
        v: &[f64],
        force: &[f64],
        air_mass: &[f64],
        acc: &mut [f64],
    ) -> bool {
        let (len, ny) = (self.len, self.ny);
        let (u, v) = (&u[..len], &v[..len]);
        let mut any = self.along.forces(u, v, ny);
        if self.any_across {
            any |= self.across.forces(u, v, 1);
        }
        // One pass over the mass slots for the sums (the same additions in the
        // same order as a pass per term, so the same bits). The ground slots'
        // accelerations are not written: nothing reads them (the integrators step
        // the masses only, `Network`'s `base..base + n`).
        let (acc, force, air_mass, v) = (&mut acc[..len], &force[..len], &air_mass[..len], v);
        let (lo, hi) = (ny, len - ny);
        let terms = acc[lo..hi]
            .iter_mut()
            .zip(&force[lo..hi])
            .zip(&air_mass[lo..hi])
            .zip(&v[lo..hi]);
        // Along: the spring before slot q (q − ny) pulls it, the one after (q) pushes.
        let fa = &self.along.f;
        let along = fa[lo - ny..hi - ny].iter().zip(&fa[lo..hi]);
        if self.any_across {
            let fc = &self.across.f;
            let across = fc[lo - 1..hi - 1].iter().zip(&fc[lo..hi]);
            for ((((a, f), am), vi), ((ab, aa), (cb, ca))) in terms.zip(along.zip(across)) {
                let x = f - am * vi;
                let x = x + (ab - aa);
                *a = x + (cb - ca);
            }
        } else {
            for ((((a, f), am), vi), (ab, aa)) in terms.zip(along) {
                let x = f - am * vi;
                *a = x + (ab - aa);
            }
        }
        any
    }
}

#[cfg(test)]
mod tests {
    use super::super::{Friction, Integrator, Network, NetworkSpec, Stepping};
    use super::*;

    fn spring(a: usize, b: Option<usize>, k: f64, c: f64) -> SpringSpec {
        SpringSpec {
            a,
            b,
            k,
            c,
            length_m: 0.1,
            strain_limit: f64::INFINITY,
            friction: None,
        }
    }

    /// A 5 × 3 grid with unequal springs everywhere, grounded ends, a slipping joint,
    /// a diagonal, a second spring at a neighbour place and one across the column
    /// boundary (which is no neighbour): every kind of spring the sort can meet.
    fn spec(grid: Option<Grid>) -> NetworkSpec {
        let (nx, ny) = (5, 3);
        let idx = |x: usize, y: usize| x * ny + y;
        let mut springs = Vec::new();
        let mut r = 0.37f64;
        let mut next = || {
            r = (r * 3.9 * (1.0 - r)).clamp(0.01, 0.99);
            r
        };
        for y in 0..ny {
            springs.push(spring(idx(0, y), None, 1e5 * (1.0 + next()), next()));
            springs.push(spring(idx(nx - 1, y), None, 1e5 * (1.0 + next()), next()));
            for x in 1..nx {
                // Built both ways round: the sort must not care.
                let (a, b) = if x % 2 == 0 {
                    (idx(x - 1, y), idx(x, y))
                } else {
                    (idx(x, y), idx(x - 1, y))
                };
                springs.push(spring(a, Some(b), 1e5 * (1.0 + next()), next()));
            }
        }
        for x in 0..nx {
            for y in 1..ny {
                springs.push(spring(
                    idx(x, y - 1),
                    Some(idx(x, y)),
                    5e4 * (1.0 + next()),
                    next(),
                ));
            }
        }
        springs.push(SpringSpec {
            friction: Some(Friction {
                static_n: 1e9,
                kinetic_n: 1e8,
            }),
            ..spring(idx(0, 1), None, 3e4, 0.2)
        });
        springs.push(spring(idx(1, 0), Some(idx(2, 1)), 2e4, 0.1));
        springs.push(spring(idx(2, 0), Some(idx(3, 0)), 7e4, 0.3));
        springs.push(spring(idx(1, 2), Some(idx(2, 0)), 4e4, 0.05));
        NetworkSpec {
            masses: (0..nx * ny).map(|i| 0.1 + 0.01 * i as f64).collect(),
            springs,
            air_damping: 3.0,
            snap_noise: Vec::new(),
            grid,
        }
    }

    /// The lattice pass written out per mass from the spec, scalar: each mass's
    /// external and air force, then (the spring before it − the one after it) along,
    /// then across, then the per-spring pass in build order, over the mass. The same
    /// order as the arrays', so the bits must agree.
    fn reference(s: &NetworkSpec, grid: Grid, u: &[f64], v: &[f64], f: &[f64]) -> Vec<f64> {
        let Grid { nx, ny } = grid;
        let (_, places) = Lattice::new(grid, &s.springs, s.masses.len()).unwrap();
        // The spring (k, c) at a place, from the spec; (0, 0) for none.
        let at = |want: &dyn Fn(&SpringSpec) -> bool| {
            s.springs
                .iter()
                .zip(&places)
                .find(|(sp, p)| **p != Place::Line && want(sp))
                .map_or((0.0, 0.0), |(sp, _)| (sp.k, sp.c))
        };
        let pair = |sp: &SpringSpec, i: usize, j: usize| {
            sp.b.is_some_and(|b| (sp.a, b) == (i, j) || (sp.a, b) == (j, i))
        };
        let mut acc = vec![0.0; nx * ny];
        for x in 0..nx {
            for y in 0..ny {
                let i = x * ny + y;
                let mut a = f[i] - s.air_damping * s.masses[i] * v[i];
                // Along: the spring from the mass (or ground) before, then after.
                let (kb, cb, ub, vb) = if x == 0 {
                    let (k, c) = at(&|sp| sp.a == i && sp.b.is_none());
                    (k, c, 0.0, 0.0)
                } else {
                    let (k, c) = at(&|sp| pair(sp, i - ny, i));
                    (k, c, u[i - ny], v[i - ny])
                };
                let (ka, ca, ua, va) = if x == nx - 1 {
                    let (k, c) = at(&|sp| sp.a == i && sp.b.is_none());
                    (k, c, 0.0, 0.0)
                } else {
                    let (k, c) = at(&|sp| pair(sp, i, i + ny));
                    (k, c, u[i + ny], v[i + ny])
                };
                let below = kb * (ub - u[i]) + cb * (vb - v[i]);
                let above = ka * (u[i] - ua) + ca * (v[i] - va);
                a += below - above;
                let (kb, cb, ub, vb) = if y == 0 {
                    (0.0, 0.0, 0.0, 0.0)
                } else {
                    let (k, c) = at(&|sp| pair(sp, i - 1, i));
                    (k, c, u[i - 1], v[i - 1])
                };
                let (ka, ca, ua, va) = if y == ny - 1 {
                    (0.0, 0.0, 0.0, 0.0)
                } else {
                    let (k, c) = at(&|sp| pair(sp, i, i + 1));
                    (k, c, u[i + 1], v[i + 1])
                };
                let below = kb * (ub - u[i]) + cb * (vb - v[i]);
                let above = ka * (u[i] - ua) + ca * (v[i] - va);
                a += below - above;
                acc[i] = a;
            }
        }
        for (sp, p) in s.springs.iter().zip(&places) {
            if *p != Place::Line {
                continue;
            }
            let (ub, vb) = sp.b.map_or((0.0, 0.0), |b| (u[b], v[b]));
            let force = sp.k * (u[sp.a] - ub) + sp.c * (v[sp.a] - vb);
            acc[sp.a] -= force;
            if let Some(b) = sp.b {
                acc[b] += force;
            }
        }
        for (a, m) in acc.iter_mut().zip(&s.masses) {
            *a *= 1.0 / m;
        }
        acc
    }

    #[test]
    fn sort_puts_each_spring_where_expected() {
        let grid = Grid { nx: 5, ny: 3 };
        let s = spec(Some(grid));
        let (_, places) = Lattice::new(grid, &s.springs, 15).unwrap();
        let lines: Vec<usize> = places
            .iter()
            .enumerate()
            .filter(|(_, p)| **p == Place::Line)
            .map(|(i, _)| i)
            .collect();
        let n = s.springs.len();
        // The joint, the diagonal, the second spring at a place, the column-boundary link.
        assert_eq!(lines, vec![n - 4, n - 3, n - 2, n - 1]);
        assert!(Lattice::new(Grid { nx: 4, ny: 3 }, &s.springs, 15).is_none());
    }

    /// The AVX2 build of the step and the baseline build agree bit for bit over a
    /// second of a plank creaking and breaking (on a CPU without AVX2 both are the
    /// baseline and the test says so).
    #[test]
    fn avx2_step_agrees_with_the_baseline_bit_for_bit() {
        let grid = Grid { nx: 5, ny: 3 };
        let mut s = spec(Some(grid));
        // A joint that slips and a spring that breaks, on the rare paths too.
        let last = s.springs.len() - 4;
        s.springs[last].friction = Some(Friction {
            static_n: 0.05,
            kinetic_n: 0.02,
        });
        // Spring 9 joins mass 4 and the loaded mass 7 along row 1.
        s.springs[9].strain_limit = 1e-6 / s.springs[9].length_m;
        s.snap_noise = (0..100)
            .map(|i| ((i * 13 % 7) as f64 - 3.0) / 3.0)
            .collect();
        let mut wide = false;
        let mut nets: Vec<Network> = [false, true]
            .iter()
            .map(|&on| {
                let mut net =
                    Network::new(&s, Integrator::Verlet, 1.0 / 48_000.0, Stepping::Fixed(1))
                        .unwrap();
                wide |= net.use_avx2(on);
                net
            })
            .collect();
        if !wide {
            println!("no AVX2 on this CPU: the baseline build only");
        }
        for i in 0..48_000 {
            let f = -30.0 * (i as f64 / 4000.0).min(1.0);
            for net in &mut nets {
                net.set_force(7, f);
                net.step();
            }
            let (a, b) = (nets[0].positions(), nets[1].positions());
            assert!(
                a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits()),
                "step {i}: the builds differ"
            );
        }
        assert!(
            nets[0].slips() > 0 && nets[0].breaks() > 0,
            "slipped {} broke {}",
            nets[0].slips(),
            nets[0].breaks()
        );
    }

    #[test]
    fn array_pass_agrees_with_the_scalar_reference_bit_for_bit() {
        let grid = Grid { nx: 5, ny: 3 };
        let s = spec(Some(grid));
        let mut net =
            Network::new(&s, Integrator::Verlet, 1.0 / 48_000.0, Stepping::Fixed(1)).unwrap();
        let n = s.masses.len();
        let mut r = 0.61f64;
        let mut next = || {
            r = (r * 3.97 * (1.0 - r)).clamp(0.01, 0.99);
            r - 0.5
        };
        for round in 0..20 {
            let u: Vec<f64> = (0..n).map(|_| 1e-3 * next()).collect();
            let v: Vec<f64> = (0..n).map(|_| 0.3 * next()).collect();
            let f: Vec<f64> = (0..n).map(|_| 50.0 * next()).collect();
            for i in 0..n {
                net.set_state(i, u[i], v[i]);
            }
            net.set_forces(&f);
            let (got, force) = net.lattice_pass().expect("the grid is a lattice");
            let want = reference(&s, grid, &u, &v, &force);
            for i in 0..n {
                assert_eq!(
                    got[i].to_bits(),
                    want[i].to_bits(),
                    "round {round}, mass {i}: {} vs {}",
                    got[i],
                    want[i]
                );
            }
        }
    }
}
