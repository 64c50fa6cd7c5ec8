//! Consent forms are Markdown; the join page shows them as HTML. Nothing of the form's own
//! markup gets through: raw HTML in the Markdown is shown as text, links are kept only to
//! `http`, `https` and `mailto` addresses, pictures become their alternative text, and
//! headings move one level down so that the page's own `<h1>` stays the only one.

use pulldown_cmark::{Event, HeadingLevel, Options, Parser, Tag, TagEnd};

/// Whether a link in a consent form may stay a link.
fn safe_url(url: &str) -> bool {
    let lower = url.trim().to_ascii_lowercase();
    ["https://", "http://", "mailto:"]
        .iter()
        .any(|scheme| lower.starts_with(scheme))
}

fn lower(level: HeadingLevel) -> HeadingLevel {
    match level {
        HeadingLevel::H1 => HeadingLevel::H2,
        HeadingLevel::H2 => HeadingLevel::H3,
        HeadingLevel::H3 => HeadingLevel::H4,
        HeadingLevel::H4 => HeadingLevel::H5,
        HeadingLevel::H5 | HeadingLevel::H6 => HeadingLevel::H6,
    }
}

/// The form's Markdown as HTML that carries none of the form's own markup.
pub(super) fn consent_html(markdown: &str) -> String {
    let options = Options::ENABLE_TABLES | Options::ENABLE_STRIKETHROUGH;
    // Per open link: whether it was kept (its end tag goes with it).
    let mut links: Vec<bool> = Vec::new();
    let events = Parser::new_ext(markdown, options).filter_map(|event| match event {
        Event::Html(text) | Event::InlineHtml(text) => Some(Event::Text(text)),
        Event::Start(Tag::Link {
            link_type,
            dest_url,
            title,
            id,
        }) => {
            let keep = safe_url(&dest_url);
            links.push(keep);
            keep.then_some(Event::Start(Tag::Link {
                link_type,
                dest_url,
                title,
                id,
            }))
        }
        Event::End(TagEnd::Link) => links
            .pop()
            .unwrap_or(false)
            .then_some(Event::End(TagEnd::Link)),
        // A picture's alternative text is the text events between these two.
        Event::Start(Tag::Image { .. }) | Event::End(TagEnd::Image) => None,
        Event::Start(Tag::Heading { level, .. }) => Some(Event::Start(Tag::Heading {
            level: lower(level),
            id: None,
            classes: Vec::new(),
            attrs: Vec::new(),
        })),
        Event::End(TagEnd::Heading(level)) => Some(Event::End(TagEnd::Heading(lower(level)))),
        other => Some(other),
    });
    let mut out = String::with_capacity(markdown.len() * 3 / 2);
    pulldown_cmark::html::push_html(&mut out, events);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn markdown_becomes_html_without_the_forms_own_markup() {
        let html = consent_html(
            "# Consent\n\nI agree to **take part**.\n\n- one\n- two\n\n\
             <script>alert(1)</script>\n\nText <b onclick=\"x()\">bold</b> \
             [ok](https://example.org/info) [bad](javascript:alert(1)) \
             ![a tracker](https://example.org/t.png)\n",
        );
        assert!(html.contains("<h2>Consent</h2>"), "{html}");
        assert!(html.contains("<strong>take part</strong>"), "{html}");
        assert!(html.contains("<li>one</li>"), "{html}");
        assert!(
            !html.contains("<script") && html.contains("&lt;script&gt;"),
            "{html}"
        );
        assert!(
            !html.contains("<b ") && html.contains("&lt;b onclick"),
            "{html}"
        );
        assert!(
            html.contains("<a href=\"https://example.org/info\">ok</a>"),
            "{html}"
        );
        assert!(
            !html.contains("javascript:") && html.contains("bad"),
            "{html}"
        );
        assert!(
            !html.contains("<img") && html.contains("a tracker"),
            "{html}"
        );
    }
}
