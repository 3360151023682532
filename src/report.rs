//! The run report: one self-contained HTML page (tables, inline SVG figures, PNG pictures embedded
//! as data URIs) plus a JSON document with every number, both contributed to by the stages.

use base64::Engine;
use serde_json::{Map, Value};
use std::path::Path;

#[derive(Clone, Debug)]
pub enum Figure {
    Svg { caption: String, svg: String },
    Png { caption: String, png: Vec<u8> },
}

#[derive(Clone, Debug, Default)]
pub struct Table {
    pub header: Vec<String>,
    pub rows: Vec<Vec<String>>,
}

impl Table {
    pub fn new(header: &[&str]) -> Self {
        Table { header: header.iter().map(|s| s.to_string()).collect(), rows: Vec::new() }
    }
    pub fn row(&mut self, cells: Vec<String>) -> &mut Self {
        self.rows.push(cells);
        self
    }
}

#[derive(Clone, Debug, Default)]
pub struct Section {
    pub title: String,
    pub paragraphs: Vec<String>,
    pub tables: Vec<Table>,
    pub figures: Vec<Figure>,
}

impl Section {
    pub fn new(title: impl Into<String>) -> Self {
        Section { title: title.into(), ..Default::default() }
    }
}

#[derive(Clone, Debug, Default)]
pub struct Report {
    pub title: String,
    pub sections: Vec<Section>,
    /// Stage name → that stage's numbers.
    pub json: Map<String, Value>,
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

impl Report {
    pub fn new(title: impl Into<String>) -> Self {
        Report { title: title.into(), ..Default::default() }
    }

    pub fn html(&self) -> String {
        let mut h = String::new();
        h += "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\">";
        h += &format!("<title>{}</title>", esc(&self.title));
        h += "<style>body{font-family:sans-serif;max-width:1000px;margin:2em auto;color:#222}\
              table{border-collapse:collapse;margin:0.5em 0}td,th{border:1px solid #bbb;padding:3px 8px;text-align:right}\
              th{background:#eee}figure{display:inline-block;margin:0.5em}figcaption{font-size:0.9em;color:#555}\
              img{image-rendering:pixelated;min-width:256px;max-width:100%}</style></head><body>\n";
        h += &format!("<h1>{}</h1>\n", esc(&self.title));
        for s in &self.sections {
            h += &format!("<h2>{}</h2>\n", esc(&s.title));
            for p in &s.paragraphs {
                h += &format!("<p>{}</p>\n", esc(p));
            }
            for t in &s.tables {
                h += "<table><tr>";
                for c in &t.header {
                    h += &format!("<th>{}</th>", esc(c));
                }
                h += "</tr>\n";
                for r in &t.rows {
                    h += "<tr>";
                    for c in r {
                        h += &format!("<td>{}</td>", esc(c));
                    }
                    h += "</tr>\n";
                }
                h += "</table>\n";
            }
            for f in &s.figures {
                match f {
                    Figure::Svg { caption, svg } => {
                        h += &format!("<figure>{svg}<figcaption>{}</figcaption></figure>\n", esc(caption));
                    }
                    Figure::Png { caption, png } => {
                        let b = base64::engine::general_purpose::STANDARD.encode(png);
                        h += &format!(
                            "<figure><img alt=\"{0}\" src=\"data:image/png;base64,{b}\"><figcaption>{0}</figcaption></figure>\n",
                            esc(caption)
                        );
                    }
                }
            }
        }
        h += "</body></html>\n";
        h
    }

    /// Write `report.html` and `report.json` into `dir` (each atomically).
    pub fn write(&self, dir: &Path) -> rockvox_io::Result<()> {
        rockvox_io::atomic::write_bytes(&dir.join("report.html"), self.html().as_bytes())?;
        let mut doc = Map::new();
        doc.insert("title".into(), Value::String(self.title.clone()));
        doc.insert("rockvox_version".into(), Value::String(env!("CARGO_PKG_VERSION").into()));
        doc.insert("stages".into(), Value::Object(self.json.clone()));
        let text = serde_json::to_string_pretty(&Value::Object(doc)).unwrap();
        rockvox_io::atomic::write_bytes(&dir.join("report.json"), text.as_bytes())
    }
}
