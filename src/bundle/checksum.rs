//! The two hashes a bundle uses: CRC-32 to detect corruption of its sections and
//! clips, FNV-1a (64-bit) to recognise unchanged export inputs.

/// CRC-32 (IEEE 802.3, reflected polynomial 0xEDB88320, as in zlib and PNG), byte at
/// a time from a table built at compile time.
pub(crate) fn crc32(bytes: &[u8]) -> u32 {
    const TABLE: [u32; 256] = {
        let mut t = [0u32; 256];
        let mut i = 0;
        while i < 256 {
            let mut c = i as u32;
            let mut k = 0;
            while k < 8 {
                c = if c & 1 != 0 {
                    0xEDB8_8320 ^ (c >> 1)
                } else {
                    c >> 1
                };
                k += 1;
            }
            t[i] = c;
            i += 1;
        }
        t
    };
    let mut c = !0u32;
    for &b in bytes {
        c = TABLE[((c ^ u32::from(b)) & 0xFF) as usize] ^ (c >> 8);
    }
    !c
}

/// FNV-1a, 64-bit (Fowler, Noll, Vo; offset basis and prime from the published
/// parameters), fed piece by piece; each piece is length-prefixed so that
/// `("ab", "c")` and `("a", "bc")` hash differently.
#[derive(Debug, Clone)]
pub(crate) struct ContentHash(u64);

impl ContentHash {
    pub(crate) fn new() -> Self {
        Self(0xcbf2_9ce4_8422_2325)
    }

    pub(crate) fn add(&mut self, bytes: &[u8]) -> &mut Self {
        for &b in (bytes.len() as u64).to_le_bytes().iter().chain(bytes) {
            self.0 ^= u64::from(b);
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
        self
    }

    pub(crate) fn finish(&self) -> u64 {
        self.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc32_matches_the_standard_check_value() {
        // The CRC-32 "check" value of the ASCII digits 1..9 (Rocksoft model).
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
    }

    #[test]
    fn content_hash_separates_pieces() {
        let a = ContentHash::new().add(b"ab").add(b"c").finish();
        let b = ContentHash::new().add(b"a").add(b"bc").finish();
        assert_ne!(a, b);
    }
}
