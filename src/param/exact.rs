//! Fixed-length arrays read strictly: `[low, high]` with exactly two elements.
//!
//! serde's arrays (`[f64; 2]`) take the first two elements of a longer TOML array
//! and ignore the rest, so `pan = [-0.2, -0.05, 99.0]` would load as
//! `[-0.2, -0.05]`. These helpers (for `#[serde(deserialize_with = …)]`) read the
//! whole array and refuse any other length.

use serde::de::{Deserialize, Deserializer, Error};

fn to_array<T, E: Error, const N: usize>(v: Vec<T>) -> Result<[T; N], E> {
    let len = v.len();
    v.try_into().map_err(|_| {
        E::invalid_length(
            len,
            &if N == 2 {
                "an array of exactly two elements [low, high]".to_owned()
            } else {
                format!("an array of exactly {N} elements")
            }
            .as_str(),
        )
    })
}

/// `[T; N]`, refusing arrays of any other length.
pub(crate) fn array<'de, D, T, const N: usize>(d: D) -> Result<[T; N], D::Error>
where
    D: Deserializer<'de>,
    T: Deserialize<'de>,
{
    to_array(Vec::<T>::deserialize(d)?)
}

/// `Option<[T; N]>`, refusing arrays of any other length.
pub(crate) fn option<'de, D, T, const N: usize>(d: D) -> Result<Option<[T; N]>, D::Error>
where
    D: Deserializer<'de>,
    T: Deserialize<'de>,
{
    Option::<Vec<T>>::deserialize(d)?.map(to_array).transpose()
}

/// `Vec<[T; N]>`, refusing inner arrays of any other length.
pub(crate) fn vec<'de, D, T, const N: usize>(d: D) -> Result<Vec<[T; N]>, D::Error>
where
    D: Deserializer<'de>,
    T: Deserialize<'de>,
{
    Vec::<Vec<T>>::deserialize(d)?
        .into_iter()
        .map(to_array)
        .collect()
}
