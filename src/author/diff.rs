//! A unified diff of two texts, line by line (for `edit --dry-run`).

/// The unified diff (3 lines of context) turning `old` into `new`, headed with
/// `name`; empty when they are the same.
pub fn unified_diff(old: &str, new: &str, name: &str) -> String {
    let a: Vec<&str> = old.lines().collect();
    let b: Vec<&str> = new.lines().collect();
    // Trim the common head and tail, then a longest-common-subsequence table on
    // what is left (edits touch a few lines, so it stays small).
    let head = a.iter().zip(&b).take_while(|(x, y)| x == y).count();
    let tail = a[head..]
        .iter()
        .rev()
        .zip(b[head..].iter().rev())
        .take_while(|(x, y)| x == y)
        .count();
    let (ma, mb) = (&a[head..a.len() - tail], &b[head..b.len() - tail]);
    if ma.is_empty() && mb.is_empty() {
        return String::new();
    }
    let (n, m) = (ma.len(), mb.len());
    let mut ops: Vec<(char, &str)> = Vec::new();
    if n.saturating_mul(m) <= 4_000_000 {
        let mut lcs = vec![0u32; (n + 1) * (m + 1)];
        for i in (0..n).rev() {
            for j in (0..m).rev() {
                lcs[i * (m + 1) + j] = if ma[i] == mb[j] {
                    lcs[(i + 1) * (m + 1) + j + 1] + 1
                } else {
                    lcs[(i + 1) * (m + 1) + j].max(lcs[i * (m + 1) + j + 1])
                };
            }
        }
        let (mut i, mut j) = (0, 0);
        while i < n || j < m {
            if i < n && j < m && ma[i] == mb[j] {
                ops.push((' ', ma[i]));
                i += 1;
                j += 1;
            } else if i < n && (j == m || lcs[(i + 1) * (m + 1) + j] >= lcs[i * (m + 1) + j + 1]) {
                ops.push(('-', ma[i]));
                i += 1;
            } else {
                ops.push(('+', mb[j]));
                j += 1;
            }
        }
    } else {
        ops.extend(ma.iter().map(|l| ('-', *l)));
        ops.extend(mb.iter().map(|l| ('+', *l)));
    }
    // One hunk around the changed middle, with up to 3 lines of context.
    let before = head.min(3);
    let after = tail.min(3);
    let start = head - before;
    let old_len = before + n + after;
    let new_len = before + m + after;
    let mut out = format!("--- {name}\n+++ {name} (edited)\n");
    out += &format!("@@ -{},{old_len} +{},{new_len} @@\n", start + 1, start + 1);
    for l in &a[start..head] {
        out += &format!(" {l}\n");
    }
    for (op, l) in ops {
        out += &format!("{op}{l}\n");
    }
    for l in &a[a.len() - tail..a.len() - tail + after] {
        out += &format!(" {l}\n");
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_changed_line() {
        let d = unified_diff("a\nb\nc\nd\n", "a\nb\nC\nd\n", "f");
        assert!(d.contains("-c\n+C\n"), "{d}");
        assert!(d.contains(" b\n") && d.contains(" d\n"), "{d}");
        assert!(unified_diff("x\n", "x\n", "f").is_empty());
    }

    /// Two edits with an unchanged line between them: the line between is context
    /// (kept, once), not removed and added again.
    #[test]
    fn a_line_between_two_changes_stays_context() {
        let d = unified_diff("a\nb\nc\n", "A\nb\nC\n", "f");
        assert!(d.ends_with("@@ -1,3 +1,3 @@\n-a\n+A\n b\n-c\n+C\n"), "{d}");
        assert!(!d.contains("-b") && !d.contains("+b"), "{d}");
    }
}
