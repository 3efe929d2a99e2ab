//! Banks.
/// A bank (stub).
#[derive(Debug)]
pub struct Bank;
