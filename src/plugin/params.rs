//! Turning a TOML options table into the ABI's parameter list.

use snell_plugin::abi::{
    PARAM_BOOL, PARAM_NUMBER, PARAM_NUMBERS, PARAM_STRING, Param, ParamList, StrRef,
};

/// Options with the storage their ABI view borrows from.
pub struct OwnedParams {
    keys: Vec<String>,
    // Owned storage the `params` pointers borrow; never read directly.
    _texts: Vec<String>,
    _arrays: Vec<Vec<f64>>,
    params: Vec<Param>,
}

// SAFETY: the raw pointers in `params` point into the owned vectors above,
// which are never mutated after construction.
unsafe impl Send for OwnedParams {}
// SAFETY: as above.
unsafe impl Sync for OwnedParams {}

impl OwnedParams {
    /// No options.
    pub fn empty() -> OwnedParams {
        OwnedParams {
            keys: vec![],
            _texts: vec![],
            _arrays: vec![],
            params: vec![],
        }
    }

    /// Converts a table; values must be numbers, booleans, strings or arrays of numbers.
    /// Errors name the offending key.
    pub fn from_table<'a>(
        table: impl IntoIterator<Item = (&'a String, &'a toml::Value)>,
    ) -> Result<OwnedParams, String> {
        let mut keys = Vec::new();
        let mut texts = Vec::new();
        let mut arrays = Vec::new();
        let mut kinds = Vec::new();
        for (k, v) in table {
            let (kind, number) = match v {
                toml::Value::Integer(i) => (PARAM_NUMBER, *i as f64),
                toml::Value::Float(f) => (PARAM_NUMBER, *f),
                toml::Value::Boolean(b) => (PARAM_BOOL, if *b { 1.0 } else { 0.0 }),
                toml::Value::String(s) => {
                    texts.push(s.clone());
                    (PARAM_STRING, (texts.len() - 1) as f64)
                }
                toml::Value::Array(a) => {
                    let nums: Option<Vec<f64>> = a
                        .iter()
                        .map(|x| match x {
                            toml::Value::Integer(i) => Some(*i as f64),
                            toml::Value::Float(f) => Some(*f),
                            _ => None,
                        })
                        .collect();
                    let Some(nums) = nums else {
                        return Err(format!("option `{k}`: arrays must hold only numbers"));
                    };
                    arrays.push(nums);
                    (PARAM_NUMBERS, (arrays.len() - 1) as f64)
                }
                other => {
                    return Err(format!(
                        "option `{k}`: a {} is not a plugin option value (use a number, boolean, string or array of numbers)",
                        other.type_str()
                    ));
                }
            };
            keys.push(k.clone());
            kinds.push((kind, number));
        }
        let mut params = Vec::with_capacity(keys.len());
        for (k, (kind, number)) in keys.iter().zip(kinds) {
            let mut p = Param {
                key: StrRef::new(k),
                kind,
                number,
                text: StrRef::new(""),
                numbers: std::ptr::null(),
                count: 0,
            };
            match kind {
                PARAM_STRING => {
                    p.text = StrRef::new(&texts[number as usize]);
                    p.number = 0.0;
                }
                PARAM_NUMBERS => {
                    let a = &arrays[number as usize];
                    p.numbers = a.as_ptr();
                    p.count = a.len();
                    p.number = 0.0;
                }
                _ => {}
            }
            params.push(p);
        }
        Ok(OwnedParams {
            keys,
            _texts: texts,
            _arrays: arrays,
            params,
        })
    }

    /// The ABI view, valid while `self` lives.
    pub fn list(&self) -> ParamList {
        ParamList {
            ptr: self.params.as_ptr(),
            len: self.params.len(),
        }
    }

    /// Number of options.
    pub fn len(&self) -> usize {
        self.keys.len()
    }

    /// True if there are no options.
    pub fn is_empty(&self) -> bool {
        self.keys.is_empty()
    }
}
