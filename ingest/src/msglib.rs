//! Where message definitions come from when a recording's own do not serve. The user's
//! `--msg-path` (a folder of `pkg/msg/Name.msg`, a ROS install prefix such as `/opt/ros/humble`,
//! a source tree) takes precedence over the recording's definitions; the standard interface
//! packages taxel ships (ROS 1 Noetic, ROS 2 Humble, written from rosbags' type stores by
//! `scripts/gen_typestores.py`) serve only a type that neither defines.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use crate::container::SchemaDef;
use crate::error::Error;
use crate::msgdef::{self, DefinitionError, Dialect};

const SHIPPED_ROS1: &str = include_str!("../typestores/ros1_noetic.msgs");
const SHIPPED_ROS2: &str = include_str!("../typestores/ros2_humble.msgs");
const SEPARATOR: &str =
    "================================================================================";

/// Folders deeper than this below `--msg-path` are not searched (a source tree or an install
/// keeps its packages a few levels down).
const MAX_DEPTH: usize = 8;

/// Where a table's definition came from, for `recording.json`.
pub fn shipped_source(dialect: Dialect) -> &'static str {
    match dialect {
        Dialect::Ros1 => "taxel's standard definitions (ROS 1 Noetic, from rosbags' type store)",
        Dialect::Ros2 => "taxel's standard definitions (ROS 2 Humble, from rosbags' type store)",
    }
}

/// Where a table's definition came from when not from the recording, and why it is kept raw
/// when no definition serves.
#[derive(Debug, Default)]
pub struct Provenance {
    pub source: Option<String>,
    pub raw_reason: Option<String>,
}

/// The user's definitions and the shipped ones.
#[derive(Debug, Default)]
pub struct MsgLibrary {
    root: Option<PathBuf>,
    /// `pkg/Name` → its `.msg` file, `pkg/srv/Name` → its `.srv` file.
    files: HashMap<String, PathBuf>,
}

/// `pkg/srv/Name_Event` → `pkg/srv/Name`: rosbag2 records service introspection under the event type.
pub fn service_of_event(type_name: &str) -> Option<String> {
    let (pkg, rest) = type_name.trim().split_once("/srv/")?;
    Some(format!("{pkg}/srv/{}", rest.strip_suffix("_Event")?))
}

impl MsgLibrary {
    /// Indexes every `msg/*.msg` and `srv/*.srv` below `msg_path` (the folder above `msg/` names
    /// the package; the shallowest file of a type wins).
    pub fn open(msg_path: Option<&Path>) -> Result<Self, Error> {
        let Some(root) = msg_path else { return Ok(Self::default()) };
        if !root.is_dir() {
            return Err(Error::malformed(
                root,
                0,
                "a folder of message definitions (--msg-path)",
                "no such folder",
            ));
        }
        let mut files = HashMap::new();
        let mut level = vec![root.to_owned()];
        for _ in 0..=MAX_DEPTH {
            let mut next = Vec::new();
            for dir in level {
                let Ok(entries) = std::fs::read_dir(&dir) else { continue };
                let mut entries: Vec<PathBuf> = entries.flatten().map(|e| e.path()).collect();
                entries.sort();
                for path in entries {
                    let hidden = path
                        .file_name()
                        .and_then(|n| n.to_str())
                        .is_none_or(|n| n.starts_with('.'));
                    if path.is_dir() && !hidden {
                        next.push(path);
                    } else if let Some(key) = type_key(&path) {
                        files.entry(key).or_insert(path);
                    }
                }
            }
            level = next;
        }
        Ok(Self { root: Some(root.to_owned()), files })
    }

    pub fn root(&self) -> Option<&Path> {
        self.root.as_deref()
    }

    /// The complete definition of `type_name` from `--msg-path`, its dependencies from there or
    /// else the shipped set; None when `--msg-path` has no file for the type itself.
    pub fn from_msg_path(
        &self,
        type_name: &str,
        dialect: Dialect,
    ) -> Result<Option<(String, PathBuf)>, DefinitionError> {
        if let Some(service) = service_of_event(type_name) {
            let Some(file) = self.files.get(&service) else { return Ok(None) };
            let srv = read(file)?;
            return Ok(Some((self.service_event(type_name, &srv, dialect)?, file.clone())));
        }
        let key = msgdef::normalise(type_name);
        let Some(file) = self.files.get(&key) else { return Ok(None) };
        let own = read(file)?;
        Ok(Some((self.complete(&key, &own, dialect)?, file.clone())))
    }

    /// The definition a channel's messages are decoded with: `--msg-path` first, then the
    /// recording's own, then (where the recording has none) taxel's standard set. A service
    /// event's `.srv` text becomes the event message rosbag2 records.
    pub fn resolve(
        &self,
        schema: Option<SchemaDef>,
        message_encoding: &str,
    ) -> Result<(Option<SchemaDef>, Provenance), Error> {
        let dialect = match message_encoding {
            "ros1" => Dialect::Ros1,
            "cdr" => Dialect::Ros2,
            _ => return Ok((schema, Provenance::default())),
        };
        let Some(schema) = schema else { return Ok((None, Provenance::default())) };
        let encoding = if dialect == Dialect::Ros1 { "ros1msg" } else { "ros2msg" };
        let with = |text: String| {
            Some(SchemaDef {
                name: schema.name.clone(),
                encoding: encoding.to_owned(),
                data: text.into_bytes(),
            })
        };
        let from = |source: String| Provenance { source: Some(source), raw_reason: None };
        let problem = |problem| Error::MsgPath {
            dir: self.root().unwrap_or(Path::new("")).to_owned(),
            type_name: schema.name.clone(),
            problem: Box::new(problem),
        };
        if let Some((text, file)) = self.from_msg_path(&schema.name, dialect).map_err(problem)? {
            return Ok((with(text), from(format!("--msg-path {}", file.display()))));
        }
        let text = String::from_utf8_lossy(&schema.data).into_owned();
        if let Some(service) = service_of_event(&schema.name) {
            if text.trim().is_empty() {
                let reason = format!(
                    "{}: no definition of the service {service} in the recording or on --msg-path",
                    schema.name
                );
                return Ok((Some(schema), Provenance { source: None, raw_reason: Some(reason) }));
            }
            if text.lines().any(|l| l.trim() == "---") {
                return match self.service_event(&schema.name, &text, dialect) {
                    Ok(event) => {
                        Ok((with(event), from(format!("the recording's definition of {service}"))))
                    }
                    Err(e) => Ok((
                        Some(schema.clone()),
                        Provenance {
                            source: None,
                            raw_reason: Some(format!("{}: {e}", schema.name)),
                        },
                    )),
                };
            }
        }
        if schema.encoding.is_empty() && schema.data.is_empty() {
            if let Some(text) = self.shipped(&schema.name, dialect) {
                return Ok((with(text), from(shipped_source(dialect).to_owned())));
            }
        }
        Ok((Some(schema), Provenance::default()))
    }

    /// The complete shipped definition of a standard type.
    pub fn shipped(&self, type_name: &str, dialect: Dialect) -> Option<String> {
        let key = msgdef::normalise(type_name);
        let own = shipped(dialect).get(&key)?;
        self.complete(&key, own, dialect).ok()
    }

    /// The definition of a service event (`pkg/srv/Name_Event`) from its service's `.srv` text:
    /// `service_msgs/ServiceEventInfo info`, then the request and the response as sequences of at
    /// most one, as rosbag2 records them.
    pub fn service_event(
        &self,
        type_name: &str,
        srv: &str,
        dialect: Dialect,
    ) -> Result<String, DefinitionError> {
        let service = service_of_event(type_name)
            .ok_or_else(|| DefinitionError::NotPkgName { name: type_name.to_owned() })?;
        let (pkg, name) = service.split_once("/srv/").expect("service_of_event gives pkg/srv/Name");
        // The service's own text ends where its dependency sections (if any) start.
        let (own, deps) = match srv.find(SEPARATOR) {
            Some(at) => (&srv[..at], &srv[at..]),
            None => (srv, ""),
        };
        let mut request = Vec::new();
        let mut response = Vec::new();
        let mut in_response = false;
        for line in own.lines() {
            if line.trim() == "---" {
                in_response = true;
            } else if in_response {
                response.push(line);
            } else {
                request.push(line);
            }
        }
        let text = format!(
            "service_msgs/ServiceEventInfo info\n{pkg}/{name}_Request[<=1] request\n{pkg}/{name}_Response[<=1] response\n\
             {SEPARATOR}\nMSG: {pkg}/{name}_Request\n{}\n{SEPARATOR}\nMSG: {pkg}/{name}_Response\n{}\n{deps}",
            request.join("\n"),
            response.join("\n")
        );
        self.complete(type_name, &text, dialect)
    }

    /// `text` with a section appended for every type it uses but does not define: from
    /// `--msg-path` first, else the shipped set.
    pub fn complete(
        &self,
        type_name: &str,
        text: &str,
        dialect: Dialect,
    ) -> Result<String, DefinitionError> {
        let mut text = text.to_owned();
        if !text.ends_with('\n') {
            text.push('\n');
        }
        loop {
            let missing = match msgdef::parse(type_name, &text, dialect) {
                Ok(_) => return Ok(text),
                Err(DefinitionError::Unresolved { types }) => types,
                Err(other) => return Err(other),
            };
            let mut found_any = false;
            for t in &missing {
                let own = match self.files.get(t) {
                    Some(file) => Some(read(file)?),
                    None => shipped(dialect).get(t).map(|s| (*s).to_owned()),
                };
                if let Some(own) = own {
                    text += &format!("{SEPARATOR}\nMSG: {t}\n{}\n", own.trim_end());
                    found_any = true;
                }
            }
            if !found_any {
                return Err(DefinitionError::Unresolved { types: missing });
            }
        }
    }
}

/// `…/pkg/msg/Name.msg` → `pkg/Name`, `…/pkg/srv/Name.srv` → `pkg/srv/Name`.
fn type_key(path: &Path) -> Option<String> {
    let ext = path.extension()?.to_str()?;
    let name = path.file_stem()?.to_str()?;
    let folder = path.parent()?;
    let pkg = folder.parent()?.file_name()?.to_str()?;
    match (ext, folder.file_name()?.to_str()?) {
        ("msg", "msg") => Some(format!("{pkg}/{name}")),
        ("srv", "srv") => Some(format!("{pkg}/srv/{name}")),
        _ => None,
    }
}

fn read(file: &Path) -> Result<String, DefinitionError> {
    std::fs::read_to_string(file)
        .map_err(|source| DefinitionError::File { path: file.to_owned(), source })
}

/// The shipped set of a dialect: `pkg/Name` → its own definition text.
fn shipped(dialect: Dialect) -> &'static HashMap<String, &'static str> {
    static ROS1: OnceLock<HashMap<String, &'static str>> = OnceLock::new();
    static ROS2: OnceLock<HashMap<String, &'static str>> = OnceLock::new();
    let (cell, text) = match dialect {
        Dialect::Ros1 => (&ROS1, SHIPPED_ROS1),
        Dialect::Ros2 => (&ROS2, SHIPPED_ROS2),
    };
    cell.get_or_init(|| {
        text.split(SEPARATOR)
            .filter_map(|section| {
                let section = section.trim_start_matches('\n');
                let (first, body) = section.split_once('\n')?;
                Some((msgdef::normalise(first.strip_prefix("MSG:")?), body))
            })
            .collect()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shipped_definitions_resolve_their_dependencies() {
        let lib = MsgLibrary::default();
        let imu = lib.shipped("sensor_msgs/msg/Imu", Dialect::Ros2).unwrap();
        let defs = msgdef::parse("sensor_msgs/msg/Imu", &imu, Dialect::Ros2).unwrap();
        assert!(
            defs.messages.contains_key("geometry_msgs/Quaternion")
                && defs.messages.contains_key("std_msgs/Header")
        );
        let header = lib.shipped("std_msgs/Header", Dialect::Ros1).unwrap();
        assert!(header.starts_with("uint32 seq\ntime stamp\nstring frame_id"), "{header}");
        assert!(lib.shipped("tactile_msgs/Nothing", Dialect::Ros2).is_none());
    }

    #[test]
    fn msg_path_finds_packages_in_installs_and_source_trees() {
        let dir = tempfile::tempdir().unwrap();
        let install = dir.path().join("opt/ros/humble/share/xela_msgs/msg");
        let source = dir.path().join("src/my_pkgs/tactile_msgs/srv");
        std::fs::create_dir_all(&install).unwrap();
        std::fs::create_dir_all(&source).unwrap();
        std::fs::write(
            install.join("Taxel.msg"),
            "std_msgs/Header header\ngeometry_msgs/Vector3 force\n",
        )
        .unwrap();
        std::fs::write(source.join("Tare.srv"), "uint8 sensor\n---\nbool ok\n").unwrap();
        let lib = MsgLibrary::open(Some(dir.path())).unwrap();
        let (text, file) =
            lib.from_msg_path("xela_msgs/msg/Taxel", Dialect::Ros2).unwrap().unwrap();
        assert_eq!(file, install.join("Taxel.msg"));
        // The dependencies the user's tree lacks come from the shipped set.
        let defs = msgdef::parse("xela_msgs/Taxel", &text, Dialect::Ros2).unwrap();
        assert_eq!(defs.get("geometry_msgs/Vector3").fields.len(), 3);
        let (event, _) =
            lib.from_msg_path("tactile_msgs/srv/Tare_Event", Dialect::Ros2).unwrap().unwrap();
        let defs = msgdef::parse("tactile_msgs/srv/Tare_Event", &event, Dialect::Ros2).unwrap();
        let names: Vec<&str> = defs.root().fields.iter().map(|f| f.name.as_str()).collect();
        assert_eq!(names, ["info", "request", "response"]);
        assert_eq!(defs.get("tactile_msgs/Tare_Response").fields[0].name, "ok");
        assert_eq!(defs.get("service_msgs/ServiceEventInfo").fields.len(), 4);
    }
}
