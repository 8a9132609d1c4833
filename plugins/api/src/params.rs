//! Typed reading of the options a pipeline hands a plugin.
//!
//! Each key must be read exactly once by the plugin; [`Params::finish`]
//! reports any key the plugin did not ask for, so a typo in a pipeline is an
//! error rather than a silently ignored option.

use crate::abi::{PARAM_BOOL, PARAM_NUMBER, PARAM_NUMBERS, PARAM_STRING, Param, ParamList};

/// The options of one plugin instance.
pub struct Params<'a> {
    list: &'a [Param],
    used: Vec<bool>,
}

impl<'a> Params<'a> {
    /// Wraps a parameter list received over the ABI.
    ///
    /// # Safety
    /// `list` must describe valid `Param`s living for `'a`.
    pub unsafe fn from_abi(list: ParamList) -> Params<'a> {
        let list = if list.len == 0 {
            &[][..]
        } else {
            // SAFETY: upheld by the caller.
            unsafe { std::slice::from_raw_parts(list.ptr, list.len) }
        };
        Params {
            used: vec![false; list.len()],
            list,
        }
    }

    /// No options at all: what a plugin's own tests hand to `create`.
    pub fn none() -> Params<'static> {
        Params {
            list: &[],
            used: Vec::new(),
        }
    }

    fn find(&mut self, key: &str) -> Option<&'a Param> {
        let i = self
            .list
            .iter()
            // SAFETY: keys are valid for 'a (see from_abi).
            .position(|p| unsafe { p.key.as_str() } == key)?;
        self.used[i] = true;
        Some(&self.list[i])
    }

    /// True if `key` was given as a string (without reading it).
    pub fn is_string(&self, key: &str) -> bool {
        self.list
            .iter()
            // SAFETY: keys are valid for 'a (see from_abi).
            .any(|p| unsafe { p.key.as_str() } == key && p.kind == PARAM_STRING)
    }

    /// A number option, if given.
    pub fn number(&mut self, key: &str) -> Result<Option<f64>, String> {
        match self.find(key) {
            None => Ok(None),
            Some(p) if p.kind == PARAM_NUMBER => Ok(Some(p.number)),
            Some(_) => Err(format!("option `{key}` must be a number")),
        }
    }

    /// A boolean option, if given.
    pub fn bool(&mut self, key: &str) -> Result<Option<bool>, String> {
        match self.find(key) {
            None => Ok(None),
            Some(p) if p.kind == PARAM_BOOL => Ok(Some(p.number != 0.0)),
            Some(_) => Err(format!("option `{key}` must be true or false")),
        }
    }

    /// A string option, if given.
    pub fn string(&mut self, key: &str) -> Result<Option<&'a str>, String> {
        match self.find(key) {
            None => Ok(None),
            // SAFETY: text is valid for 'a (see from_abi).
            Some(p) if p.kind == PARAM_STRING => Ok(Some(unsafe { p.text.as_str() })),
            Some(_) => Err(format!("option `{key}` must be a string")),
        }
    }

    /// An array-of-numbers option, if given.
    pub fn numbers(&mut self, key: &str) -> Result<Option<&'a [f64]>, String> {
        match self.find(key) {
            None => Ok(None),
            Some(p) if p.kind == PARAM_NUMBERS => Ok(Some(if p.count == 0 {
                &[][..]
            } else {
                // SAFETY: numbers are valid for 'a (see from_abi).
                unsafe { std::slice::from_raw_parts(p.numbers, p.count) }
            })),
            Some(_) => Err(format!("option `{key}` must be an array of numbers")),
        }
    }

    /// Errors if any option was not read; `known` lists the accepted keys for the message.
    pub fn finish(self, known: &[&str]) -> Result<(), String> {
        let unknown: Vec<&str> = self
            .list
            .iter()
            .zip(&self.used)
            .filter(|(_, used)| !**used)
            // SAFETY: keys are valid for 'a (see from_abi).
            .map(|(p, _)| unsafe { p.key.as_str() })
            .collect();
        if unknown.is_empty() {
            return Ok(());
        }
        let known = if known.is_empty() {
            "this plugin takes no options".to_string()
        } else {
            format!("known options: {}", known.join(", "))
        };
        Err(format!(
            "unknown option{} `{}` ({known})",
            if unknown.len() > 1 { "s" } else { "" },
            unknown.join("`, `")
        ))
    }
}
