//! OpenCV FileStorage YAML, the subset `cv::FileStorage` and EasyMocap write,
//! and EasyMocap's `intri.yml` / `extri.yml` camera pair.
//!
//! Generic YAML libraries reject these files: they start with `%YAML:1.0`
//! (YAML 1.0 directive syntax no current parser accepts) and tag matrices
//! `!!opencv-matrix`. The subset read here is what those writers produce:
//!
//! ```text
//! %YAML:1.0
//! ---
//! names:
//!   - "01"
//! K_01: !!opencv-matrix
//!   rows: 3
//!   cols: 3
//!   dt: d
//!   data: [ 1.0e+03, 0., 5.0e+02,
//!       0., 1.0e+03, 3.0e+02, 0., 0., 1. ]
//! H_01: 1080
//! ```
//!
//! Top-level keys at column 0; a value is a scalar, a flow list `[a, b]`
//! (which may span lines), a block list of `- item` lines, or a matrix
//! (`rows`, `cols`, `dt`, `data`, tagged or not). Comments (`#`) and blank
//! lines are skipped. Anything else is an error naming the line.
//!
//! EasyMocap: `intri.yml` has `names`, `K_<n>` (3x3), `dist_<n>` (1x5 or
//! 5x1, OpenCV order `k1 k2 p1 p2 k3`) and, in recent versions, `H_<n>` and
//! `W_<n>`; `extri.yml` has `R_<n>` (Rodrigues 3x1), `Rot_<n>` (3x3) and
//! `T_<n>` (3x1), `x_cam = R X + T`. When both `R_` and `Rot_` are present
//! `R_` wins, as in EasyMocap's own reader. Cameras come in the order of
//! `intri.yml`'s `names`.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use nalgebra::Matrix3;

use super::raw::{mat3, rodrigues, vec3, RawCamera};
use crate::error::{Error, Result};
use crate::io::files::read_text;
use crate::model::camera::Distortion;

/// One top-level value.
#[derive(Debug, Clone, PartialEq)]
pub enum Node {
    /// A scalar, quotes removed.
    Scalar(String),
    /// A list of scalars.
    List(Vec<String>),
    /// A matrix, row-major.
    Matrix {
        /// Rows.
        rows: usize,
        /// Columns.
        cols: usize,
        /// `rows * cols` entries.
        data: Vec<f64>,
    },
}

/// A parsed FileStorage file: top-level keys with their value and line.
#[derive(Debug, Clone)]
pub struct FileStorage {
    path: PathBuf,
    nodes: HashMap<String, (Node, usize)>,
}

fn unquote(s: &str) -> String {
    let s = s.trim();
    for q in ['"', '\''] {
        if s.len() >= 2 && s.starts_with(q) && s.ends_with(q) {
            return s[1..s.len() - 1].to_string();
        }
    }
    s.to_string()
}

/// Strips a `#` comment that is not inside quotes.
fn strip_comment(line: &str) -> &str {
    let mut quote = None;
    for (i, c) in line.char_indices() {
        match (quote, c) {
            (None, '"' | '\'') => quote = Some(c),
            (Some(q), c) if c == q => quote = None,
            (None, '#') => return &line[..i],
            _ => {}
        }
    }
    line
}

impl FileStorage {
    /// Reads and parses `path`.
    pub fn read(path: &Path) -> Result<FileStorage> {
        let text = read_text(path)?;
        FileStorage::parse(path, &text)
    }

    /// Parses `text`; `path` names it in errors.
    pub fn parse(path: &Path, text: &str) -> Result<FileStorage> {
        let lines: Vec<&str> = text.lines().map(strip_comment).collect();
        let err = |line: usize, m: String| Error::input(path, Some(line), m);
        let mut nodes = HashMap::new();
        let mut i = 0;
        while i < lines.len() {
            let line_no = i + 1;
            let raw = lines[i].trim_end();
            i += 1;
            let trimmed = raw.trim();
            if trimmed.is_empty() || trimmed.starts_with('%') || trimmed == "---" {
                continue;
            }
            if trimmed == "..." {
                break;
            }
            if raw.starts_with(char::is_whitespace) || raw.starts_with('-') {
                return Err(err(
                    line_no,
                    format!("`{trimmed}`: indented line without a key above it"),
                ));
            }
            let Some((key, rest)) = raw.split_once(':') else {
                return Err(err(line_no, format!("`{trimmed}` is not `key: value`")));
            };
            let key = key.trim().to_string();
            let mut rest = rest.trim().to_string();
            let tagged = rest.starts_with("!!opencv-matrix");
            if tagged {
                rest = rest["!!opencv-matrix".len()..].trim().to_string();
            }
            // The block under the key: following lines that are indented or
            // are list items.
            let mut block = Vec::new();
            while i < lines.len() {
                let l = lines[i].trim_end();
                if l.trim().is_empty() {
                    i += 1;
                    continue;
                }
                if !(l.starts_with(char::is_whitespace) || l.starts_with('-')) {
                    break;
                }
                block.push((i + 1, l.trim()));
                i += 1;
            }
            let node = if rest.starts_with('[') {
                // A flow list may continue on the block's lines.
                let mut text = rest.clone();
                for (_, l) in &block {
                    text.push(' ');
                    text.push_str(l);
                }
                Node::List(flow_list(&text).map_err(|m| err(line_no, format!("`{key}`: {m}")))?)
            } else if !rest.is_empty() {
                if !block.is_empty() {
                    return Err(err(
                        block[0].0,
                        format!("`{key}` has a value and an indented block"),
                    ));
                }
                Node::Scalar(unquote(&rest))
            } else if !tagged && block.first().is_some_and(|(_, l)| l.starts_with('-')) {
                let mut items = Vec::new();
                for (n, l) in &block {
                    let Some(item) = l.strip_prefix('-') else {
                        return Err(err(*n, format!("`{key}`: `{l}` is not a `- item` line")));
                    };
                    items.push(unquote(item));
                }
                Node::List(items)
            } else if !block.is_empty() {
                matrix(&key, &block).map_err(|(n, m)| err(n, m))?
            } else {
                Node::Scalar(String::new())
            };
            if nodes.insert(key.clone(), (node, line_no)).is_some() {
                return Err(err(line_no, format!("`{key}` is given twice")));
            }
        }
        Ok(FileStorage {
            path: path.to_path_buf(),
            nodes,
        })
    }

    /// The value of `key`, if present.
    pub fn get(&self, key: &str) -> Option<&Node> {
        self.nodes.get(key).map(|(n, _)| n)
    }

    fn err(&self, key: &str, m: String) -> Error {
        let line = self.nodes.get(key).map(|(_, l)| *l);
        Error::input(&self.path, line, format!("`{key}`: {m}"))
    }

    /// The matrix `key` as a flat row-major list, with its shape.
    pub fn matrix(&self, key: &str) -> Result<(usize, usize, Vec<f64>)> {
        match self.get(key) {
            Some(Node::Matrix { rows, cols, data }) => Ok((*rows, *cols, data.clone())),
            Some(_) => Err(self.err(key, "is not an !!opencv-matrix".into())),
            None => Err(Error::input(
                &self.path,
                None,
                format!("`{key}` is missing"),
            )),
        }
    }

    /// The list `key` (a single scalar counts as a list of one).
    pub fn list(&self, key: &str) -> Result<Vec<String>> {
        match self.get(key) {
            Some(Node::List(v)) => Ok(v.clone()),
            Some(Node::Scalar(s)) => Ok(vec![s.clone()]),
            Some(_) => Err(self.err(key, "is a matrix, expected a list".into())),
            None => Err(Error::input(
                &self.path,
                None,
                format!("`{key}` is missing"),
            )),
        }
    }

    /// The number `key`, or `None` when absent.
    pub fn number(&self, key: &str) -> Result<Option<f64>> {
        match self.get(key) {
            None => Ok(None),
            Some(Node::Scalar(s)) => parse_number(s)
                .map(Some)
                .ok_or_else(|| self.err(key, format!("`{s}` is not a number"))),
            Some(Node::Matrix { data, .. }) if data.len() == 1 => Ok(Some(data[0])),
            Some(_) => Err(self.err(key, "is not a number".into())),
        }
    }
}

/// Parses a FileStorage number (OpenCV writes `.Inf` and `.Nan` too).
fn parse_number(s: &str) -> Option<f64> {
    match s.trim() {
        ".Inf" | ".inf" => Some(f64::INFINITY),
        "-.Inf" | "-.inf" => Some(f64::NEG_INFINITY),
        ".Nan" | ".nan" | ".NaN" => Some(f64::NAN),
        t => t.parse().ok(),
    }
}

/// Items of `[a, b, c]`.
fn flow_list(text: &str) -> std::result::Result<Vec<String>, String> {
    let t = text.trim();
    let inner = t
        .strip_prefix('[')
        .and_then(|s| s.strip_suffix(']'))
        .ok_or_else(|| format!("`{t}` is not a list `[a, b, ...]` closed by `]`"))?;
    Ok(inner
        .split(',')
        .map(unquote)
        .filter(|s| !s.is_empty())
        .collect())
}

/// A `rows`/`cols`/`dt`/`data` block; errors carry their line.
fn matrix(key: &str, block: &[(usize, &str)]) -> std::result::Result<Node, (usize, String)> {
    let first = block[0].0;
    let (mut rows, mut cols, mut data) = (None, None, None);
    let mut j = 0;
    while j < block.len() {
        let (n, l) = block[j];
        j += 1;
        let Some((k, v)) = l.split_once(':') else {
            return Err((n, format!("`{key}`: `{l}` is not `key: value`")));
        };
        let v = v.trim();
        match k.trim() {
            "rows" | "cols" => {
                let x: usize = v
                    .parse()
                    .map_err(|_| (n, format!("`{key}`: {} `{v}` is not a count", k.trim())))?;
                if k.trim() == "rows" {
                    rows = Some(x);
                } else {
                    cols = Some(x);
                }
            }
            "dt" => {}
            "data" => {
                let mut text = v.to_string();
                while !text.trim_end().ends_with(']') && j < block.len() {
                    text.push(' ');
                    text.push_str(block[j].1);
                    j += 1;
                }
                let items = flow_list(&text).map_err(|m| (n, format!("`{key}`.data: {m}")))?;
                let values = items
                    .iter()
                    .enumerate()
                    .map(|(i, s)| {
                        parse_number(s)
                            .ok_or_else(|| (n, format!("`{key}`.data[{i}] `{s}` is not a number")))
                    })
                    .collect::<std::result::Result<Vec<f64>, _>>()?;
                data = Some(values);
            }
            other => return Err((n, format!("`{key}`: unknown matrix field `{other}`"))),
        }
    }
    let (Some(rows), Some(cols), Some(data)) = (rows, cols, data) else {
        return Err((
            first,
            format!("`{key}`: a matrix needs `rows`, `cols` and `data`"),
        ));
    };
    if rows * cols != data.len() {
        return Err((
            first,
            format!(
                "`{key}`: {rows}x{cols} matrix with {} data entries",
                data.len()
            ),
        ));
    }
    Ok(Node::Matrix { rows, cols, data })
}

/// The two files of an EasyMocap calibration at `path`: a folder holding
/// `intri.yml` and `extri.yml`, or either file (the other beside it).
fn easymocap_files(path: &Path) -> (PathBuf, PathBuf) {
    if path.is_dir() {
        return (path.join("intri.yml"), path.join("extri.yml"));
    }
    let dir = path.parent().unwrap_or(Path::new(""));
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
    if name.contains("extri") {
        (dir.join(name.replace("extri", "intri")), path.to_path_buf())
    } else {
        (path.to_path_buf(), dir.join(name.replace("intri", "extri")))
    }
}

/// Reads an EasyMocap `intri.yml` / `extri.yml` pair (see the module
/// documentation).
pub(crate) fn read_easymocap(path: &Path) -> Result<(Vec<RawCamera>, PathBuf)> {
    let (intri_path, extri_path) = easymocap_files(path);
    let intri = FileStorage::read(&intri_path)?;
    let extri = FileStorage::read(&extri_path)?;
    let names = intri.list("names")?;
    let mut out = Vec::with_capacity(names.len());
    for name in names {
        let (rows, cols, k) = intri.matrix(&format!("K_{name}"))?;
        let k: Matrix3<f64> = mat3(&k, &format!("K_{name}"))
            .map_err(|m| intri.err(&format!("K_{name}"), format!("{rows}x{cols}: {m}")))?;
        let dist_key = format!("dist_{name}");
        let dist = match intri.get(&dist_key) {
            None => None,
            Some(_) => {
                let (_, _, d) = intri.matrix(&dist_key)?;
                Some(Distortion::radial_tangential(&d).map_err(|m| intri.err(&dist_key, m))?)
            }
        };
        let size = match (
            intri.number(&format!("W_{name}"))?,
            intri.number(&format!("H_{name}"))?,
        ) {
            (Some(w), Some(h)) => Some([w, h]),
            _ => None,
        };
        let (rvec_key, rot_key, t_key) = (
            format!("R_{name}"),
            format!("Rot_{name}"),
            format!("T_{name}"),
        );
        let r = if extri.get(&rvec_key).is_some() {
            let (_, _, v) = extri.matrix(&rvec_key)?;
            rodrigues(&vec3(&v, &rvec_key).map_err(|m| extri.err(&rvec_key, m))?)
        } else if extri.get(&rot_key).is_some() {
            let (_, _, v) = extri.matrix(&rot_key)?;
            mat3(&v, &rot_key).map_err(|m| extri.err(&rot_key, m))?
        } else {
            return Err(Error::input(
                &extri_path,
                None,
                format!("camera `{name}`: neither `{rvec_key}` nor `{rot_key}` is given"),
            ));
        };
        let (_, _, t) = extri.matrix(&t_key)?;
        let t = vec3(&t, &t_key).map_err(|m| extri.err(&t_key, m))?;
        out.push(RawCamera {
            name,
            size,
            k,
            r,
            t,
            dist,
        });
    }
    Ok((out, intri_path))
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = "%YAML:1.0\n---\nnames:\n  - \"01\"\n  - '02'\nK_01: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 1.0e+03, 0., 5.0e+02,\n       0., 1.0e+03, 3.0e+02, 0., 0., 1. ]\nH_01: 1080 # height\nflow: [ a, \"b\" ]\n";

    #[test]
    fn subset_parses() {
        let fs = FileStorage::parse(Path::new("x.yml"), TEXT).unwrap();
        assert_eq!(fs.list("names").unwrap(), ["01", "02"]);
        let (r, c, d) = fs.matrix("K_01").unwrap();
        assert_eq!((r, c, d[2], d[8]), (3, 3, 500.0, 1.0));
        assert_eq!(fs.number("H_01").unwrap(), Some(1080.0));
        assert_eq!(fs.list("flow").unwrap(), ["a", "b"]);
    }

    #[test]
    fn errors_name_line_and_key() {
        let bad = TEXT.replace("0., 0., 1. ]", "0., zero, 1. ]");
        let e = FileStorage::parse(Path::new("x.yml"), &bad).unwrap_err();
        let m = e.to_string();
        assert!(
            m.contains("x.yml:10:") && m.contains("K_01") && m.contains("zero"),
            "{m}"
        );
        let bad = TEXT.replace("rows: 3", "rows: 2");
        let m = FileStorage::parse(Path::new("x.yml"), &bad)
            .unwrap_err()
            .to_string();
        assert!(m.contains("2x3 matrix with 9"), "{m}");
    }
}
