//! The paper experiment's index: `index.md`, and `index.html` with the tables as HTML and the
//! figures beside it.

use super::*;

/// The index as Markdown.
pub fn index_markdown(sections: &[Section]) -> String {
    let mut md = String::from(
        "# The paper's experiments, rerun\n\n\
         Each experiment of *Urban mobile robot routing using fast search random tree method (RRT) in obstacle environments* (Hsieh, Chen, Shieh, Askar and Jalalnezhad) \
         (as fleet implements it), rerun with `fleet experiment paper`: world, monitor and one agent \
         process per car, lockstep clock. Each run's directory is under `runs/` (or `tracking/`): \
         `replay.html` plays it in a browser.\n",
    );
    for s in sections {
        let _ = write!(
            md,
            "\n## {}\n\n- **The paper:** {}.\n- **fleet:** {}.\n",
            s.title, s.paper, s.shows
        );
        for (file, caption) in &s.figures {
            let _ = write!(md, "\n![{caption}]({file})\n\n*{caption}*\n");
        }
        for (caption, table) in &s.tables {
            let _ = write!(md, "\n**{caption}**\n\n{table}");
        }
    }
    md
}

pub(super) fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// A Markdown table (header, alignment row, body) as an HTML table.
pub fn table_html(md: &str) -> String {
    let rows: Vec<Vec<String>> = md
        .lines()
        .filter(|l| l.trim_start().starts_with('|'))
        .map(|l| {
            l.trim()
                .trim_matches('|')
                .split('|')
                .map(|c| escape(c.trim()))
                .collect()
        })
        .collect();
    let mut html = String::from("<table>\n");
    for (i, row) in rows.iter().enumerate() {
        if i == 1
            && row
                .iter()
                .all(|c| c.chars().all(|ch| matches!(ch, '-' | ':')))
        {
            continue;
        }
        let tag = if i == 0 { "th" } else { "td" };
        html.push_str("<tr>");
        for c in row {
            let _ = write!(html, "<{tag}>{c}</{tag}>");
        }
        html.push_str("</tr>\n");
    }
    html.push_str("</table>\n");
    html
}

/// The index as one HTML page, figures beside their lines.
pub fn index_html(sections: &[Section]) -> String {
    let mut html = String::from(
        "<!doctype html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\
         <title>fleet: the paper's experiments</title>\n<style>\
         body{font-family:sans-serif;max-width:1400px;margin:2em auto;padding:0 1em;color:#222}\
         section{border-top:1px solid #ccc;margin-top:2em}\
         .claims{display:grid;grid-template-columns:1fr 1fr;gap:1em}\
         .claims div{background:#f4f4f4;padding:.6em 1em;border-radius:4px}\
         figure{display:inline-block;margin:1em 1% 0 0;width:48%;vertical-align:top}\
         figure img{width:100%;border:1px solid #ddd}\
         @media (max-width:900px){figure{width:100%}}\
         table{border-collapse:collapse;margin:.5em 0}td,th{border:1px solid #ccc;padding:2px 8px;text-align:right}\
         </style></head><body>\n<h1>The paper's experiments, rerun</h1>\n<p>Each experiment of \
         <em>Urban mobile robot routing using fast search random tree method (RRT) in obstacle environments</em> (Hsieh, Chen, Shieh, Askar and Jalalnezhad) (as fleet \
         implements it), rerun with <code>fleet experiment paper</code>: world, monitor and one agent \
         process per car, lockstep clock. Each run's directory is under <code>runs/</code> (or \
         <code>tracking/</code>); its <code>replay.html</code> plays it.</p>\n",
    );
    for s in sections {
        let _ = write!(
            html,
            "<section>\n<h2>{}</h2>\n<div class=\"claims\"><div><strong>The paper:</strong> {}.</div>\
             <div><strong>fleet:</strong> {}.</div></div>\n",
            escape(&s.title),
            escape(&s.paper),
            escape(&s.shows)
        );
        for (file, caption) in &s.figures {
            let _ = writeln!(
                html,
                "<figure><img src=\"{}\" alt=\"{c}\"><figcaption>{c}</figcaption></figure>",
                escape(file),
                c = escape(caption)
            );
        }
        for (caption, table) in &s.tables {
            let _ = write!(html, "<h3>{}</h3>\n{}", escape(caption), table_html(table));
        }
        html.push_str("</section>\n");
    }
    html.push_str("</body></html>\n");
    html
}
