//! ROS message definitions (`ros1msg` and `ros2msg`), parsed from the concatenated text that
//! recordings embed: the top-level type first, then each dependency after a line of 80 `=` and
//! `MSG: pkg/Name`.

use std::collections::HashMap;

/// Which dialect a definition is written in; it decides `byte`/`char`, `Header` and time types.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dialect {
    Ros1,
    Ros2,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Primitive {
    Bool,
    Int8,
    UInt8,
    Int16,
    UInt16,
    Int32,
    UInt32,
    Int64,
    UInt64,
    Float32,
    Float64,
}

impl Primitive {
    pub fn size(self) -> usize {
        match self {
            Self::Bool | Self::Int8 | Self::UInt8 => 1,
            Self::Int16 | Self::UInt16 => 2,
            Self::Int32 | Self::UInt32 | Self::Float32 => 4,
            Self::Int64 | Self::UInt64 | Self::Float64 => 8,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub enum BaseType {
    Primitive(Primitive),
    String,
    WString,
    /// ROS1 `time` or ROS2 `builtin_interfaces/Time`.
    Time,
    /// ROS1 `duration` or ROS2 `builtin_interfaces/Duration`.
    Duration,
    /// Another message, by its normalised name `pkg/Name`.
    Message(String),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Array {
    Single,
    Fixed(usize),
    /// `T[]`, or ROS2 `T[<=N]` (same wire format, bound kept for information).
    Sequence {
        bound: Option<usize>,
    },
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Field {
    pub name: String,
    pub base: BaseType,
    pub array: Array,
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MessageDef {
    pub name: String,
    pub fields: Vec<Field>,
}

/// A top-level message and every message it uses, resolved.
#[derive(Clone, Debug)]
pub struct Definitions {
    pub dialect: Dialect,
    pub root: String,
    pub messages: HashMap<String, MessageDef>,
}

impl Definitions {
    pub fn root(&self) -> &MessageDef {
        &self.messages[&self.root]
    }

    pub fn get(&self, name: &str) -> &MessageDef {
        &self.messages[name]
    }
}

/// Why a message definition does not parse or resolve.
#[derive(Debug, thiserror::Error)]
pub enum DefinitionError {
    #[error("a dependency section starts with {found:?} instead of `MSG: pkg/Name`")]
    Section { found: String },
    #[error("in {message}: line {line} {text:?}: {problem}")]
    Line { message: String, line: usize, text: String, problem: LineProblem },
    #[error("no definition for {} (the recording does not embed it)", .types.join(", "))]
    Unresolved { types: Vec<String> },
    #[error("{name} is not pkg/Name")]
    NotPkgName { name: String },
    #[error("{}", .path.display())]
    File {
        path: std::path::PathBuf,
        #[source]
        source: std::io::Error,
    },
}

/// What is wrong with one line of a definition.
#[derive(Debug, thiserror::Error)]
pub enum LineProblem {
    #[error("expected `TYPE NAME`")]
    NotTypeName,
    #[error("{0:?} is not a field name")]
    FieldName(String),
    #[error("unclosed array in {0:?}")]
    UnclosedArray(String),
    #[error("bad array bound in {0:?}")]
    Bound(String),
    #[error("bad array size in {0:?}")]
    Size(String),
}

/// `pkg/msg/Name` → `pkg/Name`.
pub fn normalise(name: &str) -> String {
    let name = name.trim();
    match name.split('/').collect::<Vec<_>>().as_slice() {
        [pkg, "msg", n] => format!("{pkg}/{n}"),
        _ => name.to_owned(),
    }
}

fn package_of(name: &str) -> Option<&str> {
    name.split_once('/').map(|(p, _)| p)
}

/// Parses a concatenated definition of type `root_name`. Errors name the line and what was wrong.
pub fn parse(
    root_name: &str,
    text: &str,
    dialect: Dialect,
) -> Result<Definitions, DefinitionError> {
    let root = normalise(root_name);
    let mut sections: Vec<(String, Vec<&str>)> = vec![(root.clone(), Vec::new())];
    for line in text.lines() {
        let t = line.trim();
        if t.len() >= 3 && t.chars().all(|c| c == '=') {
            sections.push((String::new(), Vec::new()));
            continue;
        }
        let last = sections.last_mut().expect("at least the root");
        if last.0.is_empty() {
            if let Some(name) = t.strip_prefix("MSG:") {
                last.0 = normalise(name);
                continue;
            }
            if t.is_empty() || t.starts_with('#') {
                continue;
            }
            return Err(DefinitionError::Section { found: t.to_owned() });
        }
        last.1.push(line);
    }
    let mut messages = HashMap::new();
    for (name, lines) in sections {
        if name.is_empty() {
            continue;
        }
        let fields = parse_fields(&name, &lines, dialect)?;
        messages.entry(name.clone()).or_insert(MessageDef { name, fields });
    }
    let defs = Definitions { dialect, root, messages };
    check_resolved(&defs)?;
    Ok(defs)
}

/// The message types a single definition (no dependency sections) refers to.
pub fn dependencies(
    owner: &str,
    text: &str,
    dialect: Dialect,
) -> Result<Vec<String>, DefinitionError> {
    let lines: Vec<&str> = text.lines().collect();
    Ok(parse_fields(owner, &lines, dialect)?
        .into_iter()
        .filter_map(|f| match f.base {
            BaseType::Message(m) => Some(m),
            _ => None,
        })
        .collect())
}

fn check_resolved(defs: &Definitions) -> Result<(), DefinitionError> {
    let mut missing: Vec<String> = Vec::new();
    let mut stack = vec![defs.root.clone()];
    let mut seen = std::collections::HashSet::new();
    while let Some(name) = stack.pop() {
        if !seen.insert(name.clone()) {
            continue;
        }
        let Some(m) = defs.messages.get(&name) else {
            missing.push(name);
            continue;
        };
        for f in &m.fields {
            if let BaseType::Message(dep) = &f.base {
                stack.push(dep.clone());
            }
        }
    }
    if missing.is_empty() {
        Ok(())
    } else {
        missing.sort();
        Err(DefinitionError::Unresolved { types: missing })
    }
}

fn parse_fields(
    owner: &str,
    lines: &[&str],
    dialect: Dialect,
) -> Result<Vec<Field>, DefinitionError> {
    let mut fields = Vec::new();
    for (i, raw) in lines.iter().enumerate() {
        let line = raw.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let ctx = |problem| DefinitionError::Line {
            message: owner.to_owned(),
            line: i + 1,
            text: line.to_owned(),
            problem,
        };
        let (ty, rest) =
            line.split_once(char::is_whitespace).ok_or_else(|| ctx(LineProblem::NotTypeName))?;
        let rest = rest.trim_start();
        // A constant: `TYPE NAME=VALUE`. String constants keep the rest of the line, '#' too.
        let name_end = rest.find(|c: char| c.is_whitespace() || c == '=').unwrap_or(rest.len());
        let after_name = rest[name_end..].trim_start();
        if after_name.starts_with('=') {
            continue;
        }
        let name = &rest[..name_end];
        if name.is_empty() || !name.chars().all(|c| c.is_alphanumeric() || c == '_') {
            return Err(ctx(LineProblem::FieldName(name.to_owned())));
        }
        // Whatever follows the name (a ROS2 default value, a comment) does not change the wire format.
        let (base, array) = parse_type(ty, owner, dialect).map_err(ctx)?;
        fields.push(Field { name: name.to_owned(), base, array });
    }
    Ok(fields)
}

fn parse_type(ty: &str, owner: &str, dialect: Dialect) -> Result<(BaseType, Array), LineProblem> {
    let (base, array) = match ty.find('[') {
        None => (ty, Array::Single),
        Some(open) => {
            let inner = ty[open + 1..]
                .strip_suffix(']')
                .ok_or_else(|| LineProblem::UnclosedArray(ty.to_owned()))?;
            let array = if inner.is_empty() {
                Array::Sequence { bound: None }
            } else if let Some(b) = inner.strip_prefix("<=") {
                Array::Sequence {
                    bound: Some(b.parse().map_err(|_| LineProblem::Bound(ty.to_owned()))?),
                }
            } else {
                Array::Fixed(inner.parse().map_err(|_| LineProblem::Size(ty.to_owned()))?)
            };
            (&ty[..open], array)
        }
    };
    // ROS2 bounded strings: `string<=N`.
    let base = base.split_once("<=").map_or(base, |(b, _)| b);
    let prim = |p| BaseType::Primitive(p);
    let b = match base {
        "bool" => prim(Primitive::Bool),
        "int8" => prim(Primitive::Int8),
        "uint8" => prim(Primitive::UInt8),
        "int16" => prim(Primitive::Int16),
        "uint16" => prim(Primitive::UInt16),
        "int32" => prim(Primitive::Int32),
        "uint32" => prim(Primitive::UInt32),
        "int64" => prim(Primitive::Int64),
        "uint64" => prim(Primitive::UInt64),
        "float32" => prim(Primitive::Float32),
        "float64" => prim(Primitive::Float64),
        // ROS1: byte is a deprecated int8, char a deprecated uint8. ROS2: byte is an octet, char a uint8.
        "byte" => prim(if dialect == Dialect::Ros1 { Primitive::Int8 } else { Primitive::UInt8 }),
        "char" => prim(Primitive::UInt8),
        "string" => BaseType::String,
        "wstring" => BaseType::WString,
        "time" if dialect == Dialect::Ros1 => BaseType::Time,
        "duration" if dialect == Dialect::Ros1 => BaseType::Duration,
        "Header" => BaseType::Message("std_msgs/Header".into()),
        other => {
            let full = if other.contains('/') {
                normalise(other)
            } else {
                match package_of(owner) {
                    Some(pkg) => format!("{pkg}/{other}"),
                    None => other.to_owned(),
                }
            };
            match full.as_str() {
                "builtin_interfaces/Time" => BaseType::Time,
                "builtin_interfaces/Duration" => BaseType::Duration,
                _ => BaseType::Message(full),
            }
        }
    };
    Ok((b, array))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_constants_defaults_bounds_and_dependencies() {
        let text = "# a comment\nuint8 MODE_A=1\nstring GREETING=hello world # not a comment\nHeader header\nint32 x 5 # default\nstring<=8 name\nfloat64[<=3] b\nuint8[16] raw\nSub[] subs\n\
            ================================================================================\nMSG: std_msgs/Header\nuint32 seq\ntime stamp\nstring frame_id\n\
            ================================================================================\nMSG: pkg/Sub\nduration d\n";
        let d = parse("pkg/Top", text, Dialect::Ros1).unwrap();
        let names: Vec<&str> = d.root().fields.iter().map(|f| f.name.as_str()).collect();
        assert_eq!(names, ["header", "x", "name", "b", "raw", "subs"]);
        let f = &d.root().fields;
        assert_eq!(f[0].base, BaseType::Message("std_msgs/Header".into()));
        assert_eq!(f[3].array, Array::Sequence { bound: Some(3) });
        assert_eq!(f[4].array, Array::Fixed(16));
        assert_eq!(f[5].base, BaseType::Message("pkg/Sub".into()));
        assert_eq!(d.get("pkg/Sub").fields[0].base, BaseType::Duration);
    }

    #[test]
    fn ros2_time_and_msg_paths_are_normalised() {
        let text = "builtin_interfaces/Time stamp\ngeometry_msgs/msg/Vector3 v\n\
            ================================================================================\nMSG: geometry_msgs/msg/Vector3\nfloat64 x\n";
        let d = parse("pkg/msg/T", text, Dialect::Ros2).unwrap();
        assert_eq!(d.root, "pkg/T");
        assert_eq!(d.root().fields[0].base, BaseType::Time);
        assert_eq!(d.root().fields[1].base, BaseType::Message("geometry_msgs/Vector3".into()));
    }

    #[test]
    fn missing_dependencies_are_named() {
        let e = parse("pkg/T", "pkg/Missing m\nOther o\n", Dialect::Ros1).unwrap_err();
        assert!(
            matches!(&e, DefinitionError::Unresolved { types } if types == &["pkg/Missing", "pkg/Other"]),
            "{e}"
        );
        let e = parse("pkg/T", "int32[x y\n", Dialect::Ros1).unwrap_err();
        assert!(
            matches!(
                &e,
                DefinitionError::Line { line: 1, problem: LineProblem::UnclosedArray(_), .. }
            ),
            "{e}"
        );
    }
}
