//! Settings as data: each numeric field with its unit and valid range, so that one
//! table drives validation, `inspect` and the documentation of a model.

use std::fmt;

/// One numeric setting of a model.
#[derive(Debug, Clone, PartialEq)]
pub struct Field {
    /// Path within the model's table, as written in the patch (`strike.position`,
    /// `modes[2].ratio`).
    pub name: String,
    /// Current value.
    pub value: f64,
    /// Unit, for people (`Hz`, `s`, `dB`, `0..1`, `×`); empty for plain counts.
    pub unit: &'static str,
    /// Smallest valid value (inclusive).
    pub min: f64,
    /// Largest valid value (inclusive).
    pub max: f64,
    /// What it does, in a few words.
    pub about: &'static str,
}

impl Field {
    /// A field valid over `min..=max`.
    pub fn new(
        name: impl Into<String>,
        value: f64,
        unit: &'static str,
        (min, max): (f64, f64),
        about: &'static str,
    ) -> Self {
        Self {
            name: name.into(),
            value,
            unit,
            min,
            max,
            about,
        }
    }

    /// Why the value is invalid, if it is.
    pub fn problem(&self) -> Option<Problem> {
        let v = self.value;
        let msg = if !v.is_finite() {
            format!("{v} is not a finite number")
        } else if v < self.min || v > self.max {
            format!(
                "{v}{} is outside the valid range {}..={}{}",
                unit_suffix(self.unit),
                self.min,
                self.max,
                unit_suffix(self.unit)
            )
        } else {
            return None;
        };
        Some(Problem::new(self.name.clone(), msg))
    }
}

fn unit_suffix(unit: &str) -> String {
    if unit.is_empty() {
        String::new()
    } else {
        format!(" {unit}")
    }
}

impl fmt::Display for Field {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{:<28} {:>12} {:<6} [{} ..= {}]  {}",
            self.name,
            format!("{}", self.value),
            self.unit,
            self.min,
            self.max,
            self.about
        )
    }
}

/// A problem with one setting, named by its path within the model's table.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Problem {
    /// Path within the model's table (`strike.position`); empty for the table.
    pub field: String,
    /// What is wrong.
    pub message: String,
}

impl Problem {
    /// A problem with `field`.
    pub fn new(field: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            field: field.into(),
            message: message.into(),
        }
    }
}

impl fmt::Display for Problem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.field.is_empty() {
            f.write_str(&self.message)
        } else {
            write!(f, "{}: {}", self.field, self.message)
        }
    }
}

/// Every field that is not finite or out of its range.
pub fn check_fields(fields: &[Field]) -> Vec<Problem> {
    fields.iter().filter_map(Field::problem).collect()
}
