//! What a file's author reads when a field is wrong (`src/diagnostic.rs`), through
//! the smallest file the crate reads, a platform profile: the location line, the
//! excerpt with its caret, the did-you-mean and its threshold, and the shape
//! mistakes told in brackets.

use std::path::Path;

use animaudio::platform::{Platform, PlatformError};
use animaudio::Diagnostic;

const GOOD: &str = "rate = 48000\nchannels = 2\none_shot_codec = \"pcm16\"\n\
                    loop_codec = \"pcm16\"\nbudget_bytes = 1000\n";

/// The problems of `GOOD` with `extra` appended.
fn problems(extra: &str) -> Vec<Diagnostic> {
    match Platform::parse(&format!("{GOOD}{extra}"), Path::new("platforms/x.toml")) {
        Err(PlatformError::Invalid(d)) => d,
        other => panic!("{extra:?} accepted: {other:?}"),
    }
}

fn only(extra: &str) -> Diagnostic {
    let d = problems(extra);
    assert_eq!(d.len(), 1, "{d:#?}");
    d.into_iter().next().unwrap()
}

/// The whole display of one problem, built from where it is in the text: the
/// sixth line, its value at column 12, the caret as wide as the value.
#[test]
fn a_problem_shows_file_line_field_column_excerpt_and_caret() {
    let d = only("alignment = 3\n");
    let want = "platforms/x.toml:6: alignment: 3 is not a power of two up to 4096\n \
                --> platforms/x.toml:6:13\n  |\n6 | alignment = 3\n  |             ^";
    assert_eq!(d.to_string(), want);
    assert_eq!((d.line, d.column), (Some(6), Some(13)));
    // A value several characters wide gets a caret as wide, after a tab kept as a tab.
    let d = only("\treserved_bytes = 1000\n");
    assert_eq!(d.field, "reserved_bytes");
    assert!(
        d.excerpt.ends_with("\n  | \t                 ^^^^"),
        "{:?}",
        d.excerpt
    );
}

/// The suggestion for a misspelt key: the closest expected name, when it is within
/// a third of the word's length in edits (a swap of neighbours counts one).
#[test]
fn a_misspelt_key_gets_the_closest_name_within_a_third_of_its_length() {
    let help = |key: &str| only(&format!("{key} = 1\n")).help;
    let mean = |name: &str| Some(format!("did you mean `{name}`?"));
    // One letter lost; the closest of several near names.
    assert_eq!(help("chanels"), mean("channels"));
    assert_eq!(help("min_rat"), mean("min_rate"));
    // 12 letters allow 4 edits, not 5.
    assert_eq!(help("budget_bxxxx"), mean("budget_bytes"));
    assert_eq!(help("budget_xxxxx"), None);
    // 4 letters allow 1: a swap is one edit, two substitutions are two.
    assert_eq!(help("rtae"), mean("rate"));
    assert_eq!(help("raet"), mean("rate"));
    assert_eq!(help("rxxe"), None);
    // Insertions and deletions at either end.
    assert_eq!(help("xalignment"), mean("alignment"));
    assert_eq!(help("alignmentx"), mean("alignment"));
    assert_eq!(help("lignment"), mean("alignment"));
    let d = only("chanels = 1\n");
    assert_eq!(d.line, Some(6));
    assert!(
        d.message.starts_with("unknown field `chanels`"),
        "{}",
        d.message
    );
    assert!(
        d.to_string().ends_with("\n  = did you mean `channels`?"),
        "{d}"
    );
}

/// A misspelt value of a choice gets the same help.
#[test]
fn a_misspelt_value_gets_the_closest_variant() {
    let d = only("byte_order = \"bgi\"\n");
    assert_eq!(d.field, "byte_order");
    assert_eq!(d.help.as_deref(), Some("did you mean `big`?"));
}

/// Each shape mistake in the words of the file: which brackets to write.
#[test]
fn shape_mistakes_say_which_brackets_to_write() {
    let cases = [
        (
            "overrides = [1, 2]\n",
            "overrides",
            "overrides is written as an array, but it is a table: `[overrides]` with its fields below, or `{ key = value, … }`",
        ),
        (
            "degrade = { rate = 1 }\n",
            "degrade",
            "degrade is written as a table, but it is a list: `[...]`, or `[[degrade]]` before each entry",
        ),
        // These two are reported at the header, with no field (serde's span is the
        // table's).
        (
            "[degrade]\nrate = 1\n",
            "",
            "`[degrade]` is one table, but degrade is a list: write `[[degrade]]` (double brackets) before each entry",
        ),
        (
            "[[overrides]]\nrate = 8000\n",
            "",
            "`[[overrides]]` makes a list of tables, but overrides is one table: write `[overrides]` (single brackets), once",
        ),
        // Not a shape mistake: serde's words for TOML's types are put in TOML's.
        ("rate = [1]\n", "rate", "invalid type: array, expected u32"),
        (
            "[overrides]\nrain = 5\n",
            "overrides.rain",
            "invalid type: integer `5`, expected a table",
        ),
    ];
    for (extra, field, message) in cases {
        // `rate` twice is a duplicate key: replace it instead of adding.
        let text = if extra.starts_with("rate") {
            GOOD.replacen("rate = 48000\n", "", 1) + extra
        } else {
            GOOD.to_owned() + extra
        };
        let d = match Platform::parse(&text, Path::new("platforms/x.toml")) {
            Err(PlatformError::Invalid(d)) => d,
            other => panic!("{extra:?} accepted: {other:?}"),
        };
        assert_eq!(
            (d[0].field.as_str(), d[0].message.as_str()),
            (field, message),
            "{extra:?}"
        );
    }
}

/// A mistake at the very start of the file (offset 0, where a span over the whole
/// file would also start) still gets its column and caret.
#[test]
fn a_first_line_mistake_gets_its_caret() {
    let text = format!("chanels = 2\n{GOOD}");
    let d = match Platform::parse(&text, Path::new("platforms/x.toml")) {
        Err(PlatformError::Invalid(d)) => d,
        other => panic!("accepted: {other:?}"),
    };
    assert_eq!((d[0].line, d[0].column), (Some(1), Some(1)), "{d:?}");
    assert_eq!(d[0].excerpt, "  |\n1 | chanels = 2\n  | ^^^^^^^");
}

/// A field left out is named itself, at the table that lacks it — never the field
/// that happens to be written first (a profile starting `channels = 2` without a
/// `rate` once read "channels: missing field `rate`", caret under `channels`).
#[test]
fn a_missing_field_is_named_at_the_table_that_lacks_it() {
    let src = GOOD.replace("rate = 48000\n", "");
    assert!(src.starts_with("channels"), "{src}");
    let d = match Platform::parse(&src, Path::new("platforms/x.toml")) {
        Err(PlatformError::Invalid(d)) => d,
        other => panic!("a profile without a rate accepted: {other:?}"),
    };
    assert_eq!(d.len(), 1, "{d:#?}");
    assert_eq!(d[0].field, "rate");
    assert_eq!(d[0].message, "missing field `rate`");
    // The top level is no one line of the file.
    assert_eq!((d[0].line, d[0].column), (None, None));
    assert!(!d[0].to_string().contains("channels"), "{}", d[0]);

    // In a nested table, at its header; in an entry of a list of tables (inside
    // another list), at its own header; in an inline table, at its `{`.
    let missing = |src: &str| {
        let d = match animaudio::Behavior::parse(src, Path::new("behaviors/x.toml")) {
            Err(animaudio::BehaviorError::Invalid(d)) => d,
            other => panic!("{src:?} accepted: {other:?}"),
        };
        let all = format!("{d:#?}");
        let m: Vec<_> = d
            .into_iter()
            .filter(|d| d.message.contains("missing"))
            .collect();
        assert_eq!(m.len(), 1, "{src}: {all}");
        (m[0].field.clone(), m[0].line)
    };
    let head = "name = \"x\"\nalgorithm = \"cycle\"\nbank = \"b\"\n";
    assert_eq!(
        missing(&format!(
            "{head}[parameters.speed]\nmax = 4.0\ndefault = 0.0\n"
        )),
        ("parameters.speed.min".to_owned(), Some(4))
    );
    assert_eq!(
        missing(&format!(
            "{head}parameters = {{ speed = {{ max = 4.0, default = 0.0 }} }}\n"
        )),
        ("parameters.speed.min".to_owned(), Some(4))
    );
    // Lists of tables: the second of two `[[crossfader.layer]]` lacks its key.
    let src = "name = \"x\"\nalgorithm = \"crossfader\"\nbank = \"b\"\n\
               [crossfader]\ndrive = \"rpm\"\n\
               [[crossfader.layer]]\nclip = \"a\"\nkey = 1.0\n\
               [[crossfader.layer]]\nclip = \"b\"\n";
    assert_eq!(
        missing(src),
        ("crossfader.layer[1].key".to_owned(), Some(9))
    );
}
