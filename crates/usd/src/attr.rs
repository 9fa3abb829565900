//! Reading attributes off the composed stage, with errors that name the location.

use crate::error::{UsdError, one_line};
use crate::values;
use openusd::sdf::Value;
use openusd::usd::{Attribute, Prim, TimeCode};

/// Where errors and warnings are reported: the file as the user named it.
#[derive(Debug, Clone)]
pub(crate) struct Ctx {
    pub file: String,
}

impl Ctx {
    pub fn invalid(&self, prim: &str, attribute: &str, message: impl Into<String>) -> UsdError {
        UsdError::Invalid {
            file: self.file.clone(),
            prim: prim.to_owned(),
            attribute: attribute.to_owned(),
            message: one_line(&message.into()),
        }
    }

    pub fn unsupported(&self, prim: &str, message: impl Into<String>) -> UsdError {
        UsdError::Unsupported { file: self.file.clone(), prim: prim.to_owned(), message: one_line(&message.into()) }
    }

    pub fn parse(&self, message: impl Into<String>) -> UsdError {
        UsdError::Parse { file: self.file.clone(), message: one_line(&message.into()) }
    }

    /// An error openusd returned while reading `attribute` of `prim`.
    pub fn usd(&self, prim: &str, attribute: &str, error: &impl std::fmt::Display) -> UsdError {
        self.invalid(prim, attribute, format!("{error:#}"))
    }
}

/// One attribute of one prim, for reading with located errors.
pub(crate) struct Attr<'a> {
    pub ctx: &'a Ctx,
    pub prim: &'a str,
    pub name: String,
    pub attr: Attribute,
}

impl<'a> Attr<'a> {
    pub fn new(ctx: &'a Ctx, prim: &Prim, prim_path: &'a str, name: impl Into<String>) -> Self {
        let name = name.into();
        let attr = prim.attribute(name.as_str());
        Self { ctx, prim: prim_path, name, attr }
    }

    pub fn invalid(&self, message: impl Into<String>) -> UsdError {
        self.ctx.invalid(self.prim, &self.name, message)
    }

    fn err(&self, e: &impl std::fmt::Display) -> UsdError {
        self.ctx.usd(self.prim, &self.name, e)
    }

    /// The value at `time` (time samples interpolated, else the default); `None` when
    /// unauthored or blocked.
    pub fn at(&self, time: f64) -> Result<Option<Value>, UsdError> {
        let v = self.attr.get_at::<Value>(TimeCode::new(time)).map_err(|e| self.err(&e))?;
        Ok(v.filter(|v| !values::is_block(v)))
    }

    /// Every authored sample, sorted by time, blocked samples left out. An attribute
    /// with only a default value gives one sample at `default_time`. The flag tells
    /// whether the values came from time samples.
    pub fn samples(&self, default_time: f64) -> Result<(Vec<(f64, Value)>, bool), UsdError> {
        let query = self.attr.query();
        let mut times = query.time_sample_times().map_err(|e| self.err(&e))?;
        times.retain(|t| t.is_finite());
        times.sort_by(f64::total_cmp);
        times.dedup();
        let mut out = Vec::with_capacity(times.len());
        for t in times {
            if let Some(v) = query.get_at::<Value>(TimeCode::new(t)).map_err(|e| self.err(&e))?
                && !values::is_block(&v)
            {
                out.push((t, v));
            }
        }
        if !out.is_empty() {
            return Ok((out, true));
        }
        match query.get::<Value>().map_err(|e| self.err(&e))? {
            Some(v) if !values::is_block(&v) => Ok((vec![(default_time, v)], false)),
            _ => Ok((Vec::new(), false)),
        }
    }

    /// A metadata field on the attribute (e.g. `interpolation`), as a token.
    pub fn metadata_token(&self, key: &str) -> Result<Option<String>, UsdError> {
        let v = self.attr.get_metadata::<Value>(key).map_err(|e| self.err(&e))?;
        Ok(v.as_ref().and_then(values::token).map(str::to_owned))
    }

    pub fn scalar_at(&self, time: f64) -> Result<Option<f64>, UsdError> {
        self.convert_at(time, "a number", values::scalar)
    }

    pub fn convert_at<T>(
        &self,
        time: f64,
        expected: &str,
        convert: impl Fn(&Value) -> Option<T>,
    ) -> Result<Option<T>, UsdError> {
        match self.at(time)? {
            None => Ok(None),
            Some(v) => match convert(&v) {
                Some(x) => Ok(Some(x)),
                None => Err(self.invalid(format!("expected {expected}, got {}", values::kind(&v)))),
            },
        }
    }
}
