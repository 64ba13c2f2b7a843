//! Reading modelDescription.xml and holding it against the variable table.
//!
//! Used by the drift test below and by `package-fmu`, which refuses to package an FMU whose
//! XML and table disagree.

use crate::variables::{Causality, VarType, VARIABLES};
use quick_xml::events::{BytesStart, Event};
use quick_xml::Reader;

/// One `<ScalarVariable>` as written in the XML.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct XmlVariable {
    /// `name`.
    pub name: String,
    /// `valueReference`.
    pub vr: u32,
    /// `causality` (FMI's default "local" if absent).
    pub causality: String,
    /// `variability` (FMI's default "continuous" if absent).
    pub variability: String,
    /// `initial`, if given.
    pub initial: Option<String>,
    /// `description`, if given.
    pub description: Option<String>,
    /// The type element: Real, Integer, Boolean, String.
    pub ty: String,
    /// The type element's `start`.
    pub start: Option<String>,
    /// The type element's `unit`.
    pub unit: Option<String>,
}

/// What the checks need from modelDescription.xml.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ModelDescription {
    /// `fmiVersion`.
    pub fmi_version: String,
    /// `guid`.
    pub guid: String,
    /// `modelName`.
    pub model_name: String,
    /// `CoSimulation/@modelIdentifier`.
    pub model_identifier: String,
    /// The `CoSimulation` capability flags as (name, value).
    pub capabilities: Vec<(String, String)>,
    /// `LogCategories/Category/@name`.
    pub log_categories: Vec<String>,
    /// The variables in document order (index = position + 1).
    pub variables: Vec<XmlVariable>,
    /// `ModelStructure/Outputs/Unknown/@index`.
    pub outputs: Vec<usize>,
    /// `ModelStructure/InitialUnknowns/Unknown/@index`.
    pub initial_unknowns: Vec<usize>,
}

impl ModelDescription {
    /// The value of capability flag `name` on `<CoSimulation>`.
    pub fn capability(&self, name: &str) -> Option<&str> {
        self.capabilities
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.as_str())
    }
}

fn attrs(e: &BytesStart<'_>) -> Result<Vec<(String, String)>, String> {
    let mut out = Vec::new();
    for a in e.attributes() {
        let a = a.map_err(|err| format!("bad attribute: {err}"))?;
        let key = String::from_utf8_lossy(a.key.as_ref()).into_owned();
        let value = a
            .unescape_value()
            .map_err(|err| format!("bad value of attribute {key}: {err}"))?
            .into_owned();
        out.push((key, value));
    }
    Ok(out)
}

fn get(attrs: &[(String, String)], key: &str) -> Option<String> {
    attrs.iter().find(|(k, _)| k == key).map(|(_, v)| v.clone())
}

/// Parses the parts of modelDescription.xml that the checks need.
pub fn parse(xml: &str) -> Result<ModelDescription, String> {
    let mut reader = Reader::from_str(xml);
    let mut md = ModelDescription::default();
    let mut path: Vec<String> = Vec::new();
    let mut current: Option<XmlVariable> = None;
    loop {
        let pos = reader.buffer_position();
        let event = reader
            .read_event()
            .map_err(|e| format!("modelDescription.xml at byte {pos}: {e}"))?;
        let (start, empty) = match &event {
            Event::Start(e) => (Some(e.clone()), false),
            Event::Empty(e) => (Some(e.clone()), true),
            Event::End(_) => {
                let closed = path.pop().unwrap_or_default();
                if closed == "ScalarVariable" {
                    if let Some(v) = current.take() {
                        md.variables.push(v);
                    }
                }
                (None, false)
            }
            Event::Eof => break,
            _ => (None, false),
        };
        let Some(e) = start else { continue };
        let name = String::from_utf8_lossy(e.name().as_ref()).into_owned();
        let a = attrs(&e).map_err(|m| format!("<{name}>: {m}"))?;
        let parent = path.last().map(String::as_str).unwrap_or("");
        match (parent, name.as_str()) {
            ("", "fmiModelDescription") => {
                md.fmi_version = get(&a, "fmiVersion").unwrap_or_default();
                md.guid = get(&a, "guid").unwrap_or_default();
                md.model_name = get(&a, "modelName").unwrap_or_default();
            }
            ("fmiModelDescription", "CoSimulation") => {
                md.model_identifier = get(&a, "modelIdentifier").unwrap_or_default();
                md.capabilities = a
                    .into_iter()
                    .filter(|(k, _)| k != "modelIdentifier")
                    .collect();
            }
            ("LogCategories", "Category") => {
                md.log_categories.push(get(&a, "name").unwrap_or_default());
            }
            ("ModelVariables", "ScalarVariable") => {
                let vr = get(&a, "valueReference").unwrap_or_default();
                let var = XmlVariable {
                    name: get(&a, "name").unwrap_or_default(),
                    vr: vr
                        .parse()
                        .map_err(|_| format!("valueReference {vr:?} is not an unsigned integer"))?,
                    causality: get(&a, "causality").unwrap_or_else(|| "local".into()),
                    variability: get(&a, "variability").unwrap_or_else(|| "continuous".into()),
                    initial: get(&a, "initial"),
                    description: get(&a, "description"),
                    ..Default::default()
                };
                if empty {
                    md.variables.push(var);
                } else {
                    current = Some(var);
                }
            }
            ("ScalarVariable", ty) => {
                if let Some(v) = current.as_mut() {
                    v.ty = ty.to_string();
                    v.start = get(&a, "start");
                    v.unit = get(&a, "unit");
                }
            }
            ("Outputs" | "InitialUnknowns", "Unknown") => {
                let index = get(&a, "index").unwrap_or_default();
                let index: usize = index
                    .parse()
                    .map_err(|_| format!("Unknown index {index:?} is not an integer"))?;
                if parent == "Outputs" {
                    md.outputs.push(index);
                } else {
                    md.initial_unknowns.push(index);
                }
            }
            _ => {}
        }
        if !empty {
            path.push(name);
        }
    }
    Ok(md)
}

/// Every difference between `md` and [`VARIABLES`] (and the crate's GUID, identifier and log
/// categories), one line each; empty when they agree.
pub fn check(md: &ModelDescription) -> Vec<String> {
    let mut problems = Vec::new();
    if md.fmi_version != "2.0" {
        problems.push(format!(
            "fmiVersion is {:?}, expected \"2.0\"",
            md.fmi_version
        ));
    }
    if md.guid != crate::GUID {
        problems.push(format!(
            "guid is {:?} but the crate's GUID is {:?}",
            md.guid,
            crate::GUID
        ));
    }
    if md.model_identifier != crate::MODEL_IDENTIFIER {
        problems.push(format!(
            "modelIdentifier is {:?}, expected {:?}",
            md.model_identifier,
            crate::MODEL_IDENTIFIER
        ));
    }
    let categories: Vec<&str> = crate::logger::CATEGORIES.to_vec();
    if md.log_categories != categories {
        problems.push(format!(
            "LogCategories are {:?} but the logger uses {:?}",
            md.log_categories, categories
        ));
    }
    if md.variables.len() != VARIABLES.len() {
        problems.push(format!(
            "the XML has {} variables, the table {}",
            md.variables.len(),
            VARIABLES.len()
        ));
    }
    for (i, (x, t)) in md.variables.iter().zip(VARIABLES).enumerate() {
        let at = format!("variable {} ({:?})", i + 1, x.name);
        let mut diff = |what: &str, xml: Option<&str>, table: Option<&str>| {
            if xml != table {
                problems.push(format!(
                    "{at}: {what} is {xml:?} in the XML but {table:?} in the table"
                ));
            }
        };
        diff("name", Some(&x.name), Some(t.name));
        diff(
            "valueReference",
            Some(&x.vr.to_string()),
            Some(&t.vr.to_string()),
        );
        diff("type", Some(&x.ty), Some(t.ty.xml_name()));
        diff(
            "causality",
            Some(&x.causality),
            Some(t.causality.xml_name()),
        );
        diff(
            "variability",
            Some(&x.variability),
            Some(t.variability.xml_name()),
        );
        diff(
            "initial",
            x.initial.as_deref(),
            t.initial.map(|i| i.xml_name()),
        );
        diff("start", x.start.as_deref(), t.start);
        diff("unit", x.unit.as_deref(), t.unit);
        if x.description.as_deref().is_none_or(|d| d.trim().is_empty()) {
            problems.push(format!("{at} has no description"));
        }
        if let (Some(start), VarType::Real) = (x.start.as_deref(), t.ty) {
            if start.parse::<f64>().is_err() {
                problems.push(format!("{at}: start {start:?} is not a number"));
            }
        }
    }
    let expected_outputs: Vec<usize> = VARIABLES
        .iter()
        .enumerate()
        .filter(|(_, v)| v.causality == Causality::Output)
        .map(|(i, _)| i + 1)
        .collect();
    if md.outputs != expected_outputs {
        problems.push(format!(
            "ModelStructure/Outputs lists {:?}, expected {:?}",
            md.outputs, expected_outputs
        ));
    }
    // Outputs with initial="calculated" are exactly the initial unknowns (no states, no
    // calculated parameters in this model).
    let expected_initial: Vec<usize> = VARIABLES
        .iter()
        .enumerate()
        .filter(|(_, v)| {
            v.causality == Causality::Output
                && v.initial == Some(crate::variables::Initial::Calculated)
        })
        .map(|(i, _)| i + 1)
        .collect();
    if md.initial_unknowns != expected_initial {
        problems.push(format!(
            "ModelStructure/InitialUnknowns lists {:?}, expected {:?}",
            md.initial_unknowns, expected_initial
        ));
    }
    for (flag, value) in [
        ("canHandleVariableCommunicationStepSize", "true"),
        ("canGetAndSetFMUstate", "true"),
        ("canSerializeFMUstate", "true"),
        ("canBeInstantiatedOnlyOncePerProcess", "false"),
        ("canInterpolateInputs", "false"),
        ("maxOutputDerivativeOrder", "0"),
        ("providesDirectionalDerivative", "false"),
        ("canRunAsynchronuously", "false"),
    ] {
        if md.capability(flag) != Some(value) {
            problems.push(format!(
                "CoSimulation/@{flag} is {:?}, the implementation needs {value:?}",
                md.capability(flag)
            ));
        }
    }
    problems
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The interface, as shipped.
    const XML: &str = include_str!("../../modelDescription/modelDescription.xml");

    #[test]
    fn model_description_matches_the_variable_table() {
        let md = parse(XML).expect("modelDescription.xml parses");
        let problems = check(&md);
        assert!(problems.is_empty(), "drift:\n{}", problems.join("\n"));
    }

    #[test]
    fn a_changed_attribute_is_reported() {
        for (from, to, needle) in [
            (
                "valueReference=\"101\"",
                "valueReference=\"199\"",
                "valueReference",
            ),
            (
                "<Real start=\"0.5\" unit=\"m\"",
                "<Real start=\"0.7\" unit=\"m\"",
                "start",
            ),
            (
                "unit=\"N.m\"/></ScalarVariable>",
                "unit=\"N\"/></ScalarVariable>",
                "unit",
            ),
            (
                "<Unknown index=\"53\"/>\n    </Outputs>",
                "</Outputs>",
                "Outputs",
            ),
            ("description=\"Yaw rate\"", "", "no description"),
            (
                "canSerializeFMUstate=\"true\"",
                "canSerializeFMUstate=\"false\"",
                "canSerializeFMUstate",
            ),
        ] {
            assert!(XML.contains(from), "test edit {from:?} does not apply");
            let changed = XML.replacen(from, to, 1);
            let problems = check(&parse(&changed).expect("still parses"));
            assert!(
                problems.iter().any(|p| p.contains(needle)),
                "editing {from:?} was not caught: {problems:?}"
            );
        }
    }
}
