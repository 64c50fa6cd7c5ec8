//! Text for the SVG pictures curator draws (the coverage grid, the alignment plot, the score
//! pictures): XML escaping and numbers written the same way on every machine. The pictures are
//! built as plain text, so every crate that draws one needs these few rules, and they must be
//! the same rules everywhere: a title that one picture escapes and another does not is a broken
//! page waiting for the first product name with an `&` in it.

/// Whether XML 1.0 can carry `c` in a document.
///
/// XML 1.0 (§2.2, `Char`) allows tab, line feed and carriage return and nothing else below
/// U+0020, and never U+FFFE or U+FFFF; a parser must refuse a document holding one of them, and
/// a browser then shows an error instead of the picture. DEL and the C1 controls (U+007F to
/// U+009F) are allowed but discouraged (§2.2's note), print as nothing useful, and in SVG text
/// only come from a mis-decoded name, so they are dropped too: one rule, "no control character
/// but tab, line feed and carriage return", for every picture.
pub fn is_xml_char(c: char) -> bool {
    match c {
        '\t' | '\n' | '\r' => true,
        '\u{FFFE}' | '\u{FFFF}' => false,
        c => !c.is_control(),
    }
}

/// Escapes text for XML element content and quoted attribute values (`&`, `<`, `>`, `"` and
/// `'`), and drops the characters XML 1.0 cannot hold (see [`is_xml_char`]).
///
/// Dropping rather than replacing keeps a name readable ("prd\u{1}001" reads "prd001"); a
/// replacement character would put a visible mark in a title that the source never showed.
pub fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c if is_xml_char(c) => out.push(c),
            _ => {}
        }
    }
    out
}

/// A number with fixed decimals, or "n/a" when it is not finite; never "-0.0", which reads as
/// a negative number and is zero.
pub fn fixed(value: f64, decimals: usize) -> String {
    if !value.is_finite() {
        return "n/a".to_owned();
    }
    let text = format!("{value:.decimals$}");
    if text.starts_with('-') && text[1..].chars().all(|c| c == '0' || c == '.') {
        text[1..].to_owned()
    } else {
        text
    }
}

/// A coordinate with `decimals` decimals. Callers clamp what they draw, so a value that is not
/// finite is a bug, drawn at 0 rather than written as `NaN`, which would void the attribute.
pub fn coord(value: f64, decimals: usize) -> String {
    fixed(if value.is_finite() { value } else { 0.0 }, decimals)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escapes_the_five_markup_characters() {
        assert_eq!(
            escape(r#"a<b & "c" 'd'>"#),
            "a&lt;b &amp; &quot;c&quot; &apos;d&apos;&gt;"
        );
        // An entity already in the text is text, and is escaped again.
        assert_eq!(escape("&amp;"), "&amp;amp;");
    }

    #[test]
    fn keeps_tab_line_feed_and_carriage_return() {
        assert_eq!(escape("a\tb\nc\rd"), "a\tb\nc\rd");
    }

    #[test]
    fn drops_every_other_c0_control() {
        for code in (0u32..0x20).filter(|c| ![0x09, 0x0A, 0x0D].contains(c)) {
            let c = char::from_u32(code).unwrap();
            assert!(!is_xml_char(c), "U+{code:04X}");
            assert_eq!(escape(&format!("x{c}y")), "xy", "U+{code:04X}");
        }
    }

    #[test]
    fn drops_del_and_the_c1_controls() {
        for code in 0x7Fu32..=0x9F {
            let c = char::from_u32(code).unwrap();
            assert_eq!(escape(&format!("x{c}y")), "xy", "U+{code:04X}");
        }
    }

    #[test]
    fn drops_the_two_noncharacters_xml_forbids() {
        assert_eq!(escape("x\u{FFFE}\u{FFFF}y"), "xy");
    }

    #[test]
    fn keeps_printable_text_of_every_plane() {
        let text = "prd001 — 47 cm 210° Ünïcödé 漢字 \u{E000} \u{FFFD} 🎯";
        assert_eq!(escape(text), text);
    }

    #[test]
    fn numbers_are_fixed_and_never_negative_zero() {
        assert_eq!(fixed(1.0 / 3.0, 2), "0.33");
        assert_eq!(fixed(-0.001, 2), "0.00");
        assert_eq!(fixed(-0.4, 0), "0");
        assert_eq!(fixed(-1.5, 1), "-1.5");
        assert_eq!(fixed(f64::NAN, 2), "n/a");
        assert_eq!(fixed(f64::INFINITY, 1), "n/a");
        assert_eq!(coord(f64::NAN, 1), "0.0");
        assert_eq!(coord(12.345, 0), "12");
    }
}
