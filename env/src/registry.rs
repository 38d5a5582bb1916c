//! Environments and their controllers by name. The built-in ones are registered by `builtin`; other
//! crates (the MuJoCo simulator, the affordance search) add theirs, so that `collect`, `eval
//! --env` and online training accept any environment without a list to edit.

use std::collections::BTreeMap;

use crate::{Env, Error, Policy};

/// `--env-option key=value` settings of an environment (object sets, sizes, files).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct EnvOptions {
    values: BTreeMap<String, String>,
}

impl EnvOptions {
    /// Options from `key=value` strings.
    pub fn parse<S: AsRef<str>>(pairs: &[S]) -> Result<Self, Error> {
        let mut values = BTreeMap::new();
        for pair in pairs {
            let pair = pair.as_ref();
            let (k, v) = pair
                .split_once('=')
                .ok_or_else(|| Error::OptionSyntax { text: pair.to_owned() })?;
            values.insert(k.trim().to_owned(), v.trim().to_owned());
        }
        Ok(Self { values })
    }

    pub fn set(&mut self, key: &str, value: impl Into<String>) {
        self.values.insert(key.to_owned(), value.into());
    }

    pub fn get(&self, key: &str) -> Option<&str> {
        self.values.get(key).map(String::as_str)
    }

    /// A number option, or `default` when it is not set.
    pub fn number(&self, env: &str, key: &str, default: f64) -> Result<f64, Error> {
        match self.get(key) {
            None => Ok(default),
            Some(v) => v.parse().map_err(|_| Error::OptionValue {
                env: env.to_owned(),
                option: key.to_owned(),
                value: v.to_owned(),
                expected: "a number",
            }),
        }
    }

    /// Refuses options the environment does not know.
    pub fn only(&self, env: &str, known: &[&str]) -> Result<(), Error> {
        match self.values.keys().find(|k| !known.contains(&k.as_str())) {
            Some(k) => Err(Error::UnknownOption {
                env: env.to_owned(),
                option: k.clone(),
                known: known.iter().map(|s| s.to_string()).collect(),
            }),
            None => Ok(()),
        }
    }
}

pub type MakeEnv = Box<dyn Fn(&EnvOptions) -> Result<Box<dyn Env>, Error> + Send + Sync>;
pub type MakeController = Box<dyn Fn(&EnvOptions) -> Result<Box<dyn Policy>, Error> + Send + Sync>;

/// A hand-written policy of an environment (a PD controller, a planner).
pub struct Controller {
    pub name: &'static str,
    pub about: &'static str,
    pub make: MakeController,
}

pub struct EnvEntry {
    pub name: &'static str,
    /// Other names it answers to (gymnasium's ids).
    pub aliases: &'static [&'static str],
    pub about: &'static str,
    pub make: MakeEnv,
    pub controllers: Vec<Controller>,
}

impl EnvEntry {
    /// An environment that takes no options, with a `heuristic` controller that takes none.
    pub fn without_options(
        name: &'static str,
        aliases: &'static [&'static str],
        about: &'static str,
        env: fn() -> Box<dyn Env>,
        heuristic: (&'static str, fn() -> Box<dyn Policy>),
    ) -> Self {
        let (heuristic_about, controller) = heuristic;
        EnvEntry {
            name,
            aliases,
            about,
            make: Box::new(move |o| o.only(name, &[]).map(|_| env())),
            controllers: vec![Controller {
                name: "heuristic",
                about: heuristic_about,
                make: Box::new(move |o| o.only(name, &[]).map(|_| controller())),
            }],
        }
    }
}

#[derive(Default)]
pub struct Registry {
    entries: Vec<EnvEntry>,
}

impl Registry {
    /// Adds an environment; its name and aliases must be new.
    pub fn register(&mut self, entry: EnvEntry) -> Result<(), Error> {
        if let Some(taken) = std::iter::once(entry.name)
            .chain(entry.aliases.iter().copied())
            .find(|n| self.find(n).is_some())
        {
            return Err(Error::DuplicateEnv { name: taken.to_owned() });
        }
        self.entries.push(entry);
        Ok(())
    }

    pub fn entries(&self) -> &[EnvEntry] {
        &self.entries
    }

    fn find(&self, name: &str) -> Option<&EnvEntry> {
        self.entries.iter().find(|e| {
            e.name.eq_ignore_ascii_case(name)
                || e.aliases.iter().any(|a| a.eq_ignore_ascii_case(name))
        })
    }

    pub fn entry(&self, name: &str) -> Result<&EnvEntry, Error> {
        self.find(name).ok_or_else(|| Error::UnknownEnv {
            name: name.to_owned(),
            known: self.entries.iter().map(|e| e.name.to_owned()).collect(),
        })
    }

    /// A new environment `name` with `options`.
    pub fn make(&self, name: &str, options: &EnvOptions) -> Result<Box<dyn Env>, Error> {
        (self.entry(name)?.make)(options)
    }

    /// Controller `controller` of environment `env`.
    pub fn controller(
        &self,
        env: &str,
        controller: &str,
        options: &EnvOptions,
    ) -> Result<Box<dyn Policy>, Error> {
        let entry = self.entry(env)?;
        let c = entry.controllers.iter().find(|c| c.name == controller).ok_or_else(|| {
            Error::UnknownController {
                env: entry.name.to_owned(),
                name: controller.to_owned(),
                known: entry.controllers.iter().map(|c| c.name.to_owned()).collect(),
            }
        })?;
        (c.make)(options)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_aliases_options_and_controllers_are_looked_up() {
        let mut r = Registry::builtin();
        let none = EnvOptions::default();
        assert_eq!(r.make("CartPole-v1", &none).unwrap().id(), "CartPole-v1");
        assert_eq!(r.make("pendulum", &none).unwrap().id(), "Pendulum-v1");
        assert!(matches!(r.make("retrieval", &none), Err(Error::UnknownEnv { .. })));
        assert!(r.controller("cartpole", "heuristic", &none).is_ok());
        assert!(matches!(
            r.controller("cartpole", "planner", &none),
            Err(Error::UnknownController { .. })
        ));
        let opts = EnvOptions::parse(&["objects=1-4"]).unwrap();
        assert!(matches!(r.make("cartpole", &opts), Err(Error::UnknownOption { .. })));
        assert!(matches!(EnvOptions::parse(&["objects"]), Err(Error::OptionSyntax { .. })));
        let again = crate::cartpole::entry();
        assert!(matches!(r.register(again), Err(Error::DuplicateEnv { .. })));
        assert_eq!(opts.number("x", "size", 2.5).unwrap(), 2.5);
        let bad = EnvOptions::parse(&["size=big"]).unwrap();
        assert!(matches!(bad.number("x", "size", 1.0), Err(Error::OptionValue { .. })));
    }
}
