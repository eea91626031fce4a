//! A small typed tree for configuration (what TOML files and Python dicts hold), and a reader
//! that rejects unknown keys and wrong types, naming the key by its full path.

use crate::error::{float, Error, Result};

/// A configuration value.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    Bool(bool),
    Number(f64),
    Text(String),
    List(Vec<Value>),
    /// Keys in insertion order.
    Table(Vec<(String, Value)>),
}

impl Value {
    fn type_name(&self) -> &'static str {
        match self {
            Value::Bool(_) => "a boolean",
            Value::Number(_) => "a number",
            Value::Text(_) => "a string",
            Value::List(_) => "a list",
            Value::Table(_) => "a table",
        }
    }

    /// An empty table.
    pub fn table() -> Self {
        Value::Table(Vec::new())
    }

    /// Appends `key = value` to a table (no effect on other kinds).
    pub fn with(mut self, key: &str, value: impl Into<Value>) -> Self {
        if let Value::Table(t) = &mut self {
            t.push((key.to_string(), value.into()));
        }
        self
    }

    /// Looks up a key of a table.
    pub fn get(&self, key: &str) -> Option<&Value> {
        match self {
            Value::Table(t) => t.iter().find(|(k, _)| k == key).map(|(_, v)| v),
            _ => None,
        }
    }
}

impl From<f64> for Value {
    fn from(v: f64) -> Self {
        Value::Number(v)
    }
}
impl From<usize> for Value {
    fn from(v: usize) -> Self {
        Value::Number(v as f64)
    }
}
impl From<&str> for Value {
    fn from(v: &str) -> Self {
        Value::Text(v.to_string())
    }
}
impl From<String> for Value {
    fn from(v: String) -> Self {
        Value::Text(v)
    }
}
impl<const N: usize> From<[f64; N]> for Value {
    fn from(v: [f64; N]) -> Self {
        Value::List(v.iter().map(|x| Value::Number(*x)).collect())
    }
}
impl From<Vec<f64>> for Value {
    fn from(v: Vec<f64>) -> Self {
        Value::List(v.into_iter().map(Value::Number).collect())
    }
}
impl From<Vec<Value>> for Value {
    fn from(v: Vec<Value>) -> Self {
        Value::List(v)
    }
}

/// Reads the keys of one table; [`finish`](TableReader::finish) rejects the keys nobody read.
pub struct TableReader<'a> {
    path: String,
    entries: &'a [(String, Value)],
    used: Vec<bool>,
}

fn join(path: &str, key: &str) -> String {
    if path.is_empty() {
        key.to_string()
    } else {
        format!("{path}.{key}")
    }
}

fn wrong(path: String, expected: &str, got: &Value) -> Error {
    Error::Config {
        key: path,
        message: format!("expected {expected}, got {}", got.type_name()),
    }
}

impl<'a> TableReader<'a> {
    /// A reader of `value` (which must be a table) at `path` ("" for the root).
    pub fn new(path: &str, value: &'a Value) -> Result<Self> {
        match value {
            Value::Table(entries) => Ok(TableReader {
                path: path.to_string(),
                entries,
                used: vec![false; entries.len()],
            }),
            other => Err(wrong(
                if path.is_empty() {
                    "<root>".into()
                } else {
                    path.into()
                },
                "a table",
                other,
            )),
        }
    }

    fn take(&mut self, key: &str) -> Option<&'a Value> {
        let pos = self.entries.iter().position(|(k, _)| k == key)?;
        self.used[pos] = true;
        Some(&self.entries[pos].1)
    }

    /// The raw value of `key` (marked as read), for values of more than one shape.
    pub fn value(&mut self, key: &str) -> Option<&'a Value> {
        self.take(key)
    }

    /// The full path of `key`.
    pub fn path(&self, key: &str) -> String {
        join(&self.path, key)
    }

    /// Is `key` present?
    pub fn has(&self, key: &str) -> bool {
        self.entries.iter().any(|(k, _)| k == key)
    }

    pub fn f64_or(&mut self, key: &str, default: f64) -> Result<f64> {
        match self.take(key) {
            None => Ok(default),
            Some(Value::Number(v)) => Ok(*v),
            Some(other) => Err(wrong(self.path(key), "a number", other)),
        }
    }

    pub fn opt_f64(&mut self, key: &str) -> Result<Option<f64>> {
        match self.take(key) {
            None => Ok(None),
            Some(Value::Number(v)) => Ok(Some(*v)),
            Some(other) => Err(wrong(self.path(key), "a number", other)),
        }
    }

    /// A whole number below 1e15 (a count); `expected` says which the key accepts ("a
    /// positive integer", "an integer from 1 to 64") for the messages of a negative, fractional
    /// or non-number value. The range itself is the caller's to check (its validation), which
    /// names the key again.
    pub fn usize_or(&mut self, key: &str, default: usize, expected: &str) -> Result<usize> {
        match self.take(key) {
            None => Ok(default),
            Some(Value::Number(v)) if *v >= 0.0 && v.fract() == 0.0 && *v < 1e15 => Ok(*v as usize),
            Some(Value::Number(v)) => Err(Error::Config {
                key: self.path(key),
                message: if *v >= 1e15 {
                    format!("expected {expected} below 1e15, got {}", float(*v))
                } else {
                    format!("expected {expected}, got {}", float(*v))
                },
            }),
            Some(other) => Err(wrong(self.path(key), expected, other)),
        }
    }

    pub fn text_or(&mut self, key: &str, default: &str) -> Result<String> {
        match self.take(key) {
            None => Ok(default.to_string()),
            Some(Value::Text(s)) => Ok(s.clone()),
            Some(other) => Err(wrong(self.path(key), "a string", other)),
        }
    }

    /// A list of numbers (a single number is accepted as a list of one).
    pub fn numbers(&mut self, key: &str) -> Result<Option<Vec<f64>>> {
        match self.take(key) {
            None => Ok(None),
            Some(Value::Number(v)) => Ok(Some(vec![*v])),
            Some(Value::List(items)) => items
                .iter()
                .enumerate()
                .map(|(i, v)| match v {
                    Value::Number(x) => Ok(*x),
                    other => Err(wrong(format!("{}[{i}]", self.path(key)), "a number", other)),
                })
                .collect::<Result<Vec<f64>>>()
                .map(Some),
            Some(other) => Err(wrong(self.path(key), "a list of numbers", other)),
        }
    }

    /// A fixed-length list of numbers; `broadcast` also accepts one number for all entries.
    pub fn array_or<const N: usize>(
        &mut self,
        key: &str,
        default: [f64; N],
        broadcast: bool,
    ) -> Result<[f64; N]> {
        let path = self.path(key);
        match self.numbers(key)? {
            None => Ok(default),
            Some(v) if v.len() == N => {
                let mut a = [0.0; N];
                a.copy_from_slice(&v);
                Ok(a)
            }
            Some(v) if broadcast && v.len() == 1 => Ok([v[0]; N]),
            Some(v) => Err(Error::Config {
                key: path,
                message: format!("expected {N} numbers, got {}", v.len()),
            }),
        }
    }

    /// A sub-table (an empty one when absent).
    pub fn table(&mut self, key: &str) -> Result<Option<TableReader<'a>>> {
        let path = self.path(key);
        match self.take(key) {
            None => Ok(None),
            Some(v) => TableReader::new(&path, v).map(Some),
        }
    }

    /// A list of tables.
    pub fn tables(&mut self, key: &str) -> Result<Option<Vec<TableReader<'a>>>> {
        let path = self.path(key);
        match self.take(key) {
            None => Ok(None),
            Some(Value::List(items)) => items
                .iter()
                .enumerate()
                .map(|(i, v)| TableReader::new(&format!("{path}[{i}]"), v))
                .collect::<Result<Vec<_>>>()
                .map(Some),
            Some(other) => Err(wrong(path, "a list of tables", other)),
        }
    }

    /// Every key of this table (for tables of free names such as parameter overrides).
    pub fn remaining(&mut self) -> Vec<(String, &'a Value)> {
        let mut out = Vec::new();
        for (i, (k, v)) in self.entries.iter().enumerate() {
            if !self.used[i] {
                self.used[i] = true;
                out.push((k.clone(), v));
            }
        }
        out
    }

    /// Errors on the first key that was never read.
    pub fn finish(self) -> Result<()> {
        for (i, (k, _)) in self.entries.iter().enumerate() {
            if !self.used[i] {
                return Err(Error::Config {
                    key: join(&self.path, k),
                    message: "unknown key".into(),
                });
            }
        }
        Ok(())
    }
}
