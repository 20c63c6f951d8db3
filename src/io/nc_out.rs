//! A small layer over the pure-Rust `netcdf-writer` builder for the CF writers: names
//! instead of dimension handles, attribute values from Rust scalars and strings, and
//! one atomic write.
//!
//! **Format**: NetCDF-3 64-bit offset (CDF-2, magic `CDF\x02`), big-endian, fixed-size
//! dimensions only; readable by every NetCDF library since netCDF 3.6 (2004) and by
//! the pure-Rust reader of this crate. Text attributes are `NC_CHAR` holding UTF-8;
//! numeric attributes are `NC_DOUBLE`, `NC_INT`, `NC_SHORT` or `NC_FLOAT` as given.
//! `_FillValue` is set through the builder so that it has the variable's own type,
//! as CF §2.5.1 requires. The whole file is encoded in memory and then written with
//! the crate's one atomic-write helper ([`super::atomic::write_bytes`]).
use super::atomic::write_bytes;
use netcdf_writer::{
    DimensionId, NcAttrValue, NcFileBuilder, NcFillValueType, NcWriteOptions, NcWriteType,
    VariableId,
};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Why a CF file could not be written: the encoder, the atomic move into place, or
/// data that does not fit the file (the reason names what).
#[derive(Debug, thiserror::Error)]
pub enum CfWriteError {
    #[error("cannot write {path}: {source}")]
    Netcdf {
        path: PathBuf,
        source: netcdf_writer::Error,
    },
    #[error("cannot move {path} into place (or write its temporary file): {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: {reason}")]
    Invalid { path: PathBuf, reason: String },
}

pub(crate) use netcdf_writer::Error as NcError;

/// An attribute value: text, or one or more numbers of one type.
pub(crate) trait AttrValue {
    fn into_attr(self) -> NcAttrValue;
}

impl AttrValue for &str {
    fn into_attr(self) -> NcAttrValue {
        NcAttrValue::Chars(self.to_string())
    }
}

impl AttrValue for String {
    fn into_attr(self) -> NcAttrValue {
        NcAttrValue::Chars(self)
    }
}

impl AttrValue for f64 {
    fn into_attr(self) -> NcAttrValue {
        NcAttrValue::Doubles(vec![self])
    }
}

impl AttrValue for f32 {
    fn into_attr(self) -> NcAttrValue {
        NcAttrValue::Floats(vec![self])
    }
}

impl AttrValue for i32 {
    fn into_attr(self) -> NcAttrValue {
        NcAttrValue::Ints(vec![self])
    }
}

impl AttrValue for i16 {
    fn into_attr(self) -> NcAttrValue {
        NcAttrValue::Shorts(vec![self])
    }
}

/// A file under construction.
#[derive(Default)]
pub(crate) struct NcOut {
    b: NcFileBuilder,
    dims: HashMap<String, DimensionId>,
}

impl NcOut {
    pub fn add_dimension(&mut self, name: &str, len: usize) -> Result<(), NcError> {
        let id = self.b.add_dimension(name, len as u64)?;
        self.dims.insert(name.to_string(), id);
        Ok(())
    }

    /// A global attribute.
    pub fn add_attribute(&mut self, name: &str, value: impl AttrValue) -> Result<(), NcError> {
        self.b.add_attribute(name, value.into_attr())
    }

    /// A variable of type `T` over the named dimensions (defined before).
    pub fn add_variable<T: NcWriteType>(
        &mut self,
        name: &str,
        dims: &[&str],
    ) -> Result<Var<'_>, NcError> {
        let ids = dims
            .iter()
            .map(|d| {
                self.dims.get(*d).copied().ok_or_else(|| {
                    NcError::InvalidDefinition(format!(
                        "variable `{name}`: dimension `{d}` is not defined"
                    ))
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        let id = self.b.add_variable::<T>(name, &ids)?;
        Ok(Var { b: &mut self.b, id })
    }

    /// The encoded file.
    fn encode(&self) -> Result<Vec<u8>, NcError> {
        Ok(self.b.to_vec(NcWriteOptions::offset64())?.1)
    }
}

/// A variable of an [`NcOut`], for its attributes and values.
pub(crate) struct Var<'a> {
    b: &'a mut NcFileBuilder,
    id: VariableId,
}

impl Var<'_> {
    pub fn put_attribute(&mut self, name: &str, value: impl AttrValue) -> Result<(), NcError> {
        self.b
            .add_variable_attribute(self.id, name, value.into_attr())
    }

    /// `_FillValue`, of the variable's type.
    pub fn set_fill_value<T: NcFillValueType>(&mut self, fill: T) -> Result<(), NcError> {
        self.b.set_variable_fill_value(self.id, fill)
    }

    /// All values, row-major (the last dimension fastest).
    pub fn put_values<T: NcWriteType>(&mut self, values: &[T]) -> Result<(), NcError> {
        self.b.write_variable(self.id, values)
    }
}

/// Build a file with `build`, encode it and write it atomically to `path` (temporary
/// name in the same folder, then rename): on any failure `path` is left untouched and
/// no temporary file remains.
pub(crate) fn write_netcdf_atomic(
    path: &Path,
    build: impl FnOnce(&mut NcOut) -> Result<(), NcError>,
) -> Result<(), CfWriteError> {
    let nc_err = |source| CfWriteError::Netcdf {
        path: path.into(),
        source,
    };
    let mut out = NcOut::default();
    build(&mut out).map_err(nc_err)?;
    let bytes = out.encode().map_err(nc_err)?;
    write_bytes(path, &bytes).map_err(|source| CfWriteError::Io {
        path: path.into(),
        source,
    })
}
