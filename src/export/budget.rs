//! The memory budget: clip sizes estimated from their frames (every codec's payload
//! size follows from frames, channels and loop), degraded as the profile allows
//! until they fit, or an overflow that says which clips are largest and what would
//! fit.

use std::fmt;

use super::Item;
use crate::platform::{Degrade, Platform};

/// Clips that do not fit a platform's sound memory.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BudgetError {
    /// Platform name.
    pub platform: String,
    /// Bytes the clips need (padding included).
    pub needed: u64,
    /// Bytes available: the budget less the reservation.
    pub usable: u64,
    /// The budget and the reservation.
    pub budget: (u64, u64),
    /// The largest clips: key, bank, bytes, behaviours using it.
    pub largest: Vec<(String, String, u64, Vec<String>)>,
    /// Bytes per behaviour, largest first.
    pub per_behaviour: Vec<(String, u64)>,
    /// Behaviours that would fit together (largest first dropped), with their bytes.
    pub would_fit: (Vec<String>, u64),
    /// What the profile already degraded.
    pub degraded: Vec<String>,
}

impl fmt::Display for BudgetError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "{}: the clips need {} bytes, but {} are usable ({} budget − {} reserved)",
            self.platform, self.needed, self.usable, self.budget.0, self.budget.1
        )?;
        if !self.degraded.is_empty() {
            writeln!(f, "  already degraded: {}", self.degraded.join("; "))?;
        }
        writeln!(f, "  largest clips:")?;
        for (key, bank, bytes, users) in &self.largest {
            writeln!(
                f,
                "    {bytes:>10} bytes  {bank}/{key}  (used by {})",
                users.join(", ")
            )?;
        }
        writeln!(f, "  per behaviour:")?;
        for (name, bytes) in &self.per_behaviour {
            writeln!(f, "    {bytes:>10} bytes  {name}")?;
        }
        let (fit, bytes) = &self.would_fit;
        if fit.is_empty() {
            write!(f, "  no behaviour fits on its own")?;
        } else {
            write!(f, "  would fit: {} ({bytes} bytes)", fit.join(", "))?;
        }
        write!(
            f,
            "\n  to fit everything, give the profile degrade = [\"rate\", \"mono\"], lower rates in [overrides], or a larger budget_bytes"
        )
    }
}

impl std::error::Error for BudgetError {}

fn padded(bytes: u64, alignment: u32) -> u64 {
    bytes.div_ceil(u64::from(alignment)) * u64::from(alignment)
}

fn total(platform: &Platform, items: &[Item]) -> u64 {
    items
        .iter()
        .map(|it| padded(it.estimate(it.target), platform.alignment))
        .sum()
}

/// Degrade `items` as `platform` allows until their estimated size fits. Returns
/// what was degraded, for people.
///
/// # Errors
/// [`BudgetError`] when they still do not fit.
pub(crate) fn fit(
    platform: &Platform,
    items: &mut [Item],
) -> Result<Vec<String>, Box<BudgetError>> {
    let usable = platform.usable_bytes();
    let mut degraded = Vec::new();
    let before = total(platform, items);
    for step in &platform.degrade {
        while total(platform, items) > usable {
            match step {
                Degrade::Rate => {
                    let top = items.iter().map(|it| it.target.rate).max().unwrap_or(0);
                    let next = (top / 2).max(platform.min_rate);
                    if next >= top {
                        break;
                    }
                    for it in items.iter_mut() {
                        it.target.rate = it.target.rate.min(next);
                    }
                    degraded.push(format!("rates lowered to at most {next} Hz"));
                }
                Degrade::Mono => {
                    if items.iter().all(|it| it.target.channels == 1) {
                        break;
                    }
                    for it in items.iter_mut() {
                        it.target.channels = 1;
                    }
                    degraded.push("stereo clips mixed to mono".to_owned());
                }
            }
        }
    }
    let after = total(platform, items);
    if after <= usable {
        if !degraded.is_empty() {
            degraded.push(format!("{before} → {after} bytes of {usable} usable"));
        }
        return Ok(degraded);
    }
    let sizes: Vec<u64> = items.iter().map(|it| it.estimate(it.target)).collect();
    let mut e = overflow(platform, items, &sizes);
    e.degraded = degraded;
    Err(Box::new(e))
}

/// The overflow error for `items` of `sizes` payload bytes each.
pub(crate) fn overflow(platform: &Platform, items: &[Item], sizes: &[u64]) -> BudgetError {
    let a = platform.alignment;
    let usable = platform.usable_bytes();
    let mut order: Vec<usize> = (0..items.len()).collect();
    order.sort_by_key(|&i| std::cmp::Reverse(sizes[i]));
    let largest = order
        .iter()
        .take(8)
        .map(|&i| {
            let it = &items[i];
            (
                it.key.clone(),
                it.bank.clone(),
                padded(sizes[i], a),
                it.users.clone(),
            )
        })
        .collect();
    // Bytes per behaviour: a clip shared by several counts for each of them.
    let mut per: std::collections::BTreeMap<String, u64> = Default::default();
    for (it, &s) in items.iter().zip(sizes) {
        for u in &it.users {
            *per.entry(u.clone()).or_default() += padded(s, a);
        }
    }
    let mut per_behaviour: Vec<(String, u64)> = per.into_iter().collect();
    per_behaviour.sort_by_key(|(n, b)| (std::cmp::Reverse(*b), n.clone()));
    // What would fit: the smallest behaviours first, while their clips fit.
    let mut fit = Vec::new();
    let mut used = std::collections::BTreeSet::new();
    let mut bytes = 0u64;
    for (name, _) in per_behaviour.iter().rev() {
        let extra: u64 = items
            .iter()
            .enumerate()
            .filter(|(i, it)| it.users.contains(name) && !used.contains(i))
            .map(|(i, _)| padded(sizes[i], a))
            .sum();
        if bytes + extra <= usable {
            bytes += extra;
            fit.push(name.clone());
            for (i, it) in items.iter().enumerate() {
                if it.users.contains(name) {
                    used.insert(i);
                }
            }
        }
    }
    BudgetError {
        platform: platform.name.clone(),
        needed: sizes.iter().map(|&s| padded(s, a)).sum(),
        usable,
        budget: (platform.budget_bytes, platform.reserved_bytes),
        largest,
        per_behaviour,
        would_fit: (fit, bytes),
        degraded: Vec::new(),
    }
}
