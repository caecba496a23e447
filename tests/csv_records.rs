//! The CSV loaders' record limit is the parser's own: on any text (quotes anywhere,
//! `\r`, `\n` and `\r\n` line ends mixed), a file is refused for `max_line_bytes`
//! exactly when a record the CSV grammar makes is longer, at that record's line, and
//! never for a record that fits. An independent reading of the grammar (RFC 4180 as
//! `csv-core` takes it: a quote opens a field only at its start, `""` inside quotes is
//! a quote, a line end is `\n`, `\r\n` or `\r`, blank lines are skipped) is the oracle.

use btr::io::csv::{parse_demonstration, parse_observations};
use btr::{ErrorKind, Limits};
use proptest::prelude::*;

/// One record as the grammar makes it: the line it starts on, and its bytes (from its
/// first byte to its line end, excluded).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Record {
    line: u64,
    bytes: usize,
}

/// The records of `text`, by the grammar alone.
fn records(text: &[u8]) -> Vec<Record> {
    #[derive(PartialEq)]
    enum State {
        Between,
        FieldStart,
        Unquoted,
        Quoted,
        QuoteInQuoted,
    }
    let mut out = Vec::new();
    let mut state = State::Between;
    let mut line = 1u64;
    let mut after_cr = false;
    let mut start = (0u64, 0usize); // line and offset of the current record
    for (at, &b) in text.iter().enumerate() {
        let line_end = b == b'\n' || b == b'\r';
        let here = line;
        match state {
            State::Between if line_end => {}
            State::Between => {
                start = (here, at);
                state = State::FieldStart;
            }
            _ => {}
        }
        // The byte in the record's state (Between was left above for a non-line end).
        let ends = match state {
            State::Between => false,
            State::FieldStart => match b {
                b'"' => {
                    state = State::Quoted;
                    false
                }
                b',' => false,
                _ if line_end => true,
                _ => {
                    state = State::Unquoted;
                    false
                }
            },
            State::Unquoted => match b {
                b',' => {
                    state = State::FieldStart;
                    false
                }
                _ => line_end,
            },
            State::Quoted => {
                if b == b'"' {
                    state = State::QuoteInQuoted;
                }
                false
            }
            State::QuoteInQuoted => match b {
                b'"' => {
                    state = State::Quoted;
                    false
                }
                b',' => {
                    state = State::FieldStart;
                    false
                }
                _ if line_end => true,
                _ => {
                    state = State::Unquoted;
                    false
                }
            },
        };
        if ends {
            out.push(Record {
                line: start.0,
                bytes: at - start.1,
            });
            state = State::Between;
        }
        if b == b'\r' || (b == b'\n' && !after_cr) {
            line += 1;
        }
        after_cr = b == b'\r';
    }
    if state != State::Between {
        out.push(Record {
            line: start.0,
            bytes: text.len() - start.1,
        });
    }
    out
}

/// The line a message names (`line N`), if it names one.
fn line_of(message: &str) -> Option<u64> {
    let at = message.find("line ")? + 5;
    let digits: String = message[at..]
        .chars()
        .take_while(char::is_ascii_digit)
        .collect();
    digits.parse().ok()
}

/// Checks the loader's verdict on `text` (read as an observation log using no column)
/// against the grammar's records.
fn check(text: &[u8], max_line_bytes: usize) -> Result<(), TestCaseError> {
    let limits = Limits {
        max_line_bytes,
        ..Limits::default()
    };
    let records = records(text);
    let first_long = records.iter().position(|r| r.bytes > max_line_bytes);
    match parse_observations(text, "log", &[], &limits) {
        Ok(rows) => {
            prop_assert_eq!(first_long, None, "accepted: {:?}", records);
            prop_assert_eq!(rows.len(), records.len() - 1);
        }
        Err(error) => {
            let message = error.message();
            let at = line_of(message).and_then(|line| records.iter().position(|r| r.line == line));
            if message.contains("max_line_bytes") {
                prop_assert_eq!(error.kind(), ErrorKind::Parse);
                prop_assert!(first_long.is_some(), "refused, none too long: {}", message);
                prop_assert_eq!(at, first_long, "{} {:?}", message, records);
            } else {
                // Refused for another reason at a record: it and those before fit.
                let upto = match at {
                    Some(at) => at,
                    None if message.contains("header") => 0,
                    None => {
                        return Err(TestCaseError::fail(format!("no line: {message}")));
                    }
                };
                prop_assert!(
                    first_long.is_none_or(|long| long > upto),
                    "{} {:?}",
                    message,
                    records
                );
            }
        }
    }
    Ok(())
}

/// Texts of quotes, separators, the three line ends and a few other bytes, anywhere.
fn texts() -> impl Strategy<Value = Vec<u8>> {
    let byte = prop::sample::select(vec![
        b'a', b'a', b'1', b' ', b',', b'"', b'"', b'\r', b'\n', b'\n',
    ]);
    prop::collection::vec(byte, 0..400).prop_map(|mut body| {
        let mut text = b"h\n".to_vec();
        text.append(&mut body);
        text
    })
}

/// Tables of short records whose fields may be quoted and hold line ends and quotes.
fn tables() -> impl Strategy<Value = Vec<u8>> {
    let field = prop::collection::vec(
        prop::sample::select(vec![b'x', b'"', b'\r', b'\n', b',']),
        0..6,
    )
    .prop_map(|content| {
        let mut field = vec![b'"'];
        for b in content {
            if b == b'"' {
                field.push(b'"');
            }
            field.push(b);
        }
        field.push(b'"');
        field
    });
    let end = prop::sample::select(vec![&b"\n"[..], &b"\r\n"[..], &b"\r"[..]]);
    prop::collection::vec((field, end), 1..40).prop_map(|rows| {
        let mut text = b"h\n".to_vec();
        for (field, end) in rows {
            text.extend(field);
            text.extend(end);
        }
        text
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 3000, ..ProptestConfig::default() })]

    #[test]
    fn the_record_limit_is_the_grammars_on_any_text(text in texts(), max in 1usize..24) {
        check(&text, max)?;
    }

    #[test]
    fn quoted_line_ends_and_quotes_count_in_their_record(text in tables(), max in 1usize..24) {
        check(&text, max)?;
    }

    /// The same table with `\n`, `\r\n` or `\r` line ends reads the same, and a bad value
    /// is named at the same line.
    #[test]
    fn every_line_end_reads_alike(
        rows in prop::collection::vec(prop::collection::vec(-1000i32..1000, 2), 2..30),
        bad in any::<prop::sample::Index>(),
    ) {
        let bad = bad.index(rows.len());
        let mut read = Vec::new();
        for end in ["\n", "\r\n", "\r"] {
            let text = |broken: Option<usize>| -> String {
                let mut text = format!("a,v{end}");
                for (t, row) in rows.iter().enumerate() {
                    let first = if Some(t) == broken { "x".to_string() } else { row[0].to_string() };
                    text += &format!("{first},{}{end}", row[1]);
                }
                text
            };
            let limits = Limits { max_line_bytes: 16, ..Limits::default() };
            let demo = parse_demonstration(text(None).as_bytes(), "run", &["a"], &["v"], &limits)
                .unwrap();
            let error = parse_demonstration(text(Some(bad)).as_bytes(), "run", &["a"], &["v"], &limits)
                .unwrap_err();
            read.push((demo, error.message().to_string()));
        }
        for (demo, message) in &read {
            prop_assert_eq!(demo, &read[0].0);
            prop_assert!(message.contains(&format!("line {}", bad + 2)), "{}", message);
        }
    }
}

#[test]
fn a_stray_quote_in_an_ignored_column_leaves_the_next_quoted_field_bounded() {
    // The quote inside `x"y` is a character of that field; the quote opening line 4's
    // first field is never closed: that record runs to the end of the text.
    let mut text = String::from("t,a,v\n0,0.1,0.5\nx\"y,0.5,0.1\n\"");
    text += &"1,0.5,0.1\n".repeat(10_000);
    let limits = Limits {
        max_line_bytes: 1000,
        ..Limits::default()
    };
    let error = parse_demonstration(text.as_bytes(), "run", &["a"], &["v"], &limits).unwrap_err();
    assert!(error.message().contains("line 4"), "{error}");
    assert!(error.message().contains("max_line_bytes = 1000"), "{error}");
    // Closed at the end, the field is one record of 100,000 bytes: refused the same.
    text += "\",0.9,-0.5\n";
    let error = parse_demonstration(text.as_bytes(), "run", &["a"], &["v"], &limits).unwrap_err();
    assert!(error.message().contains("line 4"), "{error}");
}

#[test]
fn a_file_with_carriage_return_line_ends_only_is_read() {
    let mut text = String::from("t,a,v\r");
    for t in 0..200_000 {
        text += &format!("{t},{},0.5\r", (t % 100) as f64 / 100.0);
    }
    assert!(text.len() > 2 << 20);
    let demo =
        parse_demonstration(text.as_bytes(), "run", &["a"], &["v"], &Limits::default()).unwrap();
    assert_eq!(demo.samples(), 200_000);
    assert_eq!(demo.sensors[150_001], [0.01]);
}

#[test]
fn a_record_exactly_at_the_limit_is_read_and_one_byte_more_is_not() {
    for end in ["\n", "\r\n", "\r", ""] {
        let limits = Limits {
            max_line_bytes: 12,
            ..Limits::default()
        };
        // "0.1234567,1" is 11 bytes, "0.12345678,1" 12, "0.123456789,1" 13.
        for (value, fits) in [("0.12345678", true), ("0.123456789", false)] {
            let text = format!("a,v\n0.5,0\n{value},1{end}");
            let result = parse_demonstration(text.as_bytes(), "run", &["a"], &["v"], &limits);
            assert_eq!(result.is_ok(), fits, "{value:?} {end:?}: {result:?}");
        }
    }
}
