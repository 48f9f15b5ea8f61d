//! OpenSim ExternalLoads files (`*_grf.xml`): which columns of the force file act on which
//! body. [`read`], [`parse`].
//!
//! ```text
//! <OpenSimDocument Version="...">                (optional wrapper)
//!   <ExternalLoads name="...">
//!     <objects>
//!       <ExternalForce name="right">
//!         <isDisabled> false </isDisabled>                       (optional)
//!         <applied_to_body> calcn_r </applied_to_body>
//!         <force_expressed_in_body> ground </force_expressed_in_body>
//!         <point_expressed_in_body> ground </point_expressed_in_body>
//!         <force_identifier> ground_force_v </force_identifier>  (columns + x, y, z)
//!         <point_identifier> ground_force_p </point_identifier>  (optional: none = no point)
//!         <torque_identifier> ground_torque_ </torque_identifier> (optional)
//!       </ExternalForce> ...
//!     </objects>
//!     <datafile> subject01_walk1_grf.mot </datafile>              (optional)
//!   </ExternalLoads>
//! </OpenSimDocument>
//! ```
//!
//! Only forces and points expressed in `ground` are supported (an error names the force, the
//! frame and the line); a disabled force is kept with `disabled` set; a force without a
//! point identifier is refused (kinecon applies every force at a point).

use crate::xml::{self, Element};
use crate::FormatError;
use std::path::Path;

/// One `<ExternalForce>`.
#[derive(Debug, Clone, PartialEq)]
pub struct ExternalForceSpec {
    /// Its `name` attribute (empty if none).
    pub name: String,
    /// `applied_to_body`.
    pub body: String,
    /// The force columns: `force_identifier` + `x`, `y`, `z`.
    pub force_columns: [String; 3],
    /// The point columns: `point_identifier` + `x`, `y`, `z`.
    pub point_columns: [String; 3],
    /// The free-moment columns: `torque_identifier` + `x`, `y`, `z` (None without one).
    pub torque_columns: Option<[String; 3]>,
    /// `isDisabled` is true.
    pub disabled: bool,
    /// 1-based line of the `<ExternalForce>` element.
    pub line: usize,
}

impl ExternalForceSpec {
    /// The column group of the force: `force_identifier` without its trailing `_v` (or `v`),
    /// as kinecon names a group (`ground_force` for `ground_force_v`).
    pub fn group(&self) -> String {
        let id = self.force_columns[0].strip_suffix('x').unwrap_or_default();
        id.strip_suffix("_v")
            .or_else(|| id.strip_suffix('v'))
            .unwrap_or(id)
            .to_string()
    }
}

/// An ExternalLoads file.
#[derive(Debug, Clone, PartialEq)]
pub struct ExternalLoads {
    /// The `name` attribute of `<ExternalLoads>`.
    pub name: String,
    /// `<datafile>` (trimmed; None when absent or empty).
    pub datafile: Option<String>,
    /// The `<ExternalForce>`s in file order.
    pub forces: Vec<ExternalForceSpec>,
}

/// Reads an ExternalLoads XML file.
pub fn read(path: impl AsRef<Path>) -> Result<ExternalLoads, FormatError> {
    let path = path.as_ref();
    let text = crate::error::read_text_limited(
        path,
        crate::MAX_DOC_FILE_BYTES,
        "formats::MAX_DOC_FILE_BYTES",
    )?;
    parse(&text, &path.display().to_string())
}

/// Parses the text of an ExternalLoads file; `file` names it in errors.
pub fn parse(text: &str, file: &str) -> Result<ExternalLoads, FormatError> {
    let root = xml::parse(text, file)?;
    let loads = if root.name == "ExternalLoads" {
        &root
    } else {
        root.child("ExternalLoads").ok_or_else(|| {
            FormatError::text(
                file,
                root.line,
                format!("no <ExternalLoads> element (the root is <{}>)", root.name),
            )
        })?
    };
    let objects = loads
        .child("objects")
        .ok_or_else(|| FormatError::text(file, loads.line, "<ExternalLoads> has no <objects>"))?;
    let mut forces = Vec::new();
    for e in &objects.children {
        if e.name != "ExternalForce" {
            return Err(FormatError::text(
                file,
                e.line,
                format!(
                    "<{}> in <objects>: only <ExternalForce> is supported",
                    e.name
                ),
            ));
        }
        forces.push(force(e, file)?);
    }
    if forces.is_empty() {
        return Err(FormatError::text(
            file,
            objects.line,
            "<objects> has no <ExternalForce>",
        ));
    }
    let datafile = loads
        .child("datafile")
        .map(|d| d.text.trim().to_string())
        .filter(|d| !d.is_empty());
    Ok(ExternalLoads {
        name: loads.attribute("name").unwrap_or_default().to_string(),
        datafile,
        forces,
    })
}

/// The trimmed text of child `name` (None when absent or blank).
fn field<'e>(e: &'e Element, name: &str) -> Option<&'e str> {
    e.child(name)
        .map(|c| c.text.trim())
        .filter(|t| !t.is_empty())
}

/// One `<ExternalForce>` element.
fn force(e: &Element, file: &str) -> Result<ExternalForceSpec, FormatError> {
    let name = e.attribute("name").unwrap_or_default().to_string();
    let err = |line: usize, msg: String| {
        FormatError::text(file, line, format!("ExternalForce `{name}`: {msg}"))
    };
    let line_of = |n: &str| e.child(n).map_or(e.line, |c| c.line);
    let need = |n: &str| field(e, n).ok_or_else(|| err(line_of(n), format!("no <{n}>")));
    let body = need("applied_to_body")?.to_string();
    for frame in ["force_expressed_in_body", "point_expressed_in_body"] {
        let f = field(e, frame).unwrap_or("ground");
        if f != "ground" {
            return Err(err(
                line_of(frame),
                format!(
                    "<{frame}> is `{f}`: only ground is supported (forces and points in the \
                     laboratory frame)"
                ),
            ));
        }
    }
    let xyz = |id: &str| ["x", "y", "z"].map(|c| format!("{id}{c}"));
    let disabled = match field(e, "isDisabled").map(|s| s.to_ascii_lowercase()) {
        None => false,
        Some(s) if s == "false" || s == "0" => false,
        Some(s) if s == "true" || s == "1" => true,
        Some(s) => {
            return Err(err(
                line_of("isDisabled"),
                format!("<isDisabled> is `{s}`, not true or false"),
            ))
        }
    };
    Ok(ExternalForceSpec {
        force_columns: xyz(need("force_identifier")?),
        point_columns: xyz(need("point_identifier")?),
        torque_columns: field(e, "torque_identifier").map(xyz),
        body,
        disabled,
        line: e.line,
        name,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const ONE: &str = "<OpenSimDocument><ExternalLoads name=\"x\"><objects>\n\
        <ExternalForce name=\"r\">\n<applied_to_body> calcn_r </applied_to_body>\n\
        <force_expressed_in_body> ground </force_expressed_in_body>\n\
        <force_identifier> ground_force_v </force_identifier>\n\
        <point_identifier>ground_force_p</point_identifier>\n\
        <torque_identifier> ground_torque_ </torque_identifier>\n\
        </ExternalForce></objects><datafile> w.mot </datafile></ExternalLoads></OpenSimDocument>";

    #[test]
    fn reads_the_columns_and_the_body() {
        let l = parse(ONE, "one.xml").expect("parses");
        assert_eq!(l.datafile.as_deref(), Some("w.mot"));
        let f = &l.forces[0];
        assert_eq!(
            (f.name.as_str(), f.body.as_str(), f.line),
            ("r", "calcn_r", 2)
        );
        assert_eq!(f.force_columns[2], "ground_force_vz");
        assert_eq!(f.point_columns[0], "ground_force_px");
        assert_eq!(
            f.torque_columns.as_ref().map(|t| t[1].as_str()),
            Some("ground_torque_y")
        );
        assert_eq!(f.group(), "ground_force");
        assert!(!f.disabled);
    }

    #[test]
    fn a_frame_other_than_ground_is_refused_with_its_line() {
        let doc = ONE.replace(
            "<force_expressed_in_body> ground <",
            "<force_expressed_in_body> calcn_r <",
        );
        let e = parse(&doc, "one.xml").expect_err("refused").to_string();
        assert!(e.contains("one.xml, line 4"), "{e}");
        assert!(e.contains("only ground is supported"), "{e}");
        let e = parse(&ONE.replace("applied_to_body", "body"), "one.xml")
            .expect_err("no body")
            .to_string();
        assert!(e.contains("no <applied_to_body>"), "{e}");
    }
}
