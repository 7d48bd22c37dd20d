//! One-dimensional `.npy` columns (numpy's own format, read with `npyz`), converted to the
//! type a table needs: floats as f64 (from `f4`/`f8`), indices as u64 (from any integer
//! type, never negative), flags as bool (from `b1` or an integer 0/1).

use std::fs::File;
use std::io::BufReader;
use std::path::Path;

use anyhow::{Context as _, bail};
use npyz::{DType, NpyFile, TypeChar};

/// An opened `.npy` file with its element type.
struct Opened {
    npy: NpyFile<BufReader<File>>,
    kind: TypeChar,
    bytes: u64,
}

fn open(path: &Path, shape_of: &str) -> anyhow::Result<(Opened, Vec<u64>)> {
    let file = File::open(path).with_context(|| format!("failed to open {shape_of}"))?;
    let npy = NpyFile::new(BufReader::new(file))
        .with_context(|| format!("{shape_of} is not a .npy file"))?;
    let DType::Plain(ts) = npy.dtype() else {
        bail!("{shape_of} holds a structured array; write a plain numeric array");
    };
    if npy.order() != npyz::Order::C && npy.shape().len() > 1 {
        bail!("{shape_of} is in Fortran order; write it with np.save (C order)");
    }
    let shape = npy.shape().to_vec();
    Ok((
        Opened {
            kind: ts.type_char(),
            bytes: ts.size_field(),
            npy,
        },
        shape,
    ))
}

/// Every value of an array of floats (`f4` or `f8`), with its shape; `name` is how messages
/// call the file.
///
/// # Errors
/// The file missing, not `.npy`, or of another type.
pub fn read_floats(path: &Path, name: &str) -> anyhow::Result<(Vec<f64>, Vec<u64>)> {
    let (o, shape) = open(path, name)?;
    let values = match (o.kind, o.bytes) {
        (TypeChar::Float, 8) => o.npy.into_vec::<f64>()?,
        (TypeChar::Float, 4) => o
            .npy
            .into_vec::<f32>()?
            .into_iter()
            .map(f64::from)
            .collect(),
        (k, b) => bail!(
            "{name} holds {}{b} values; write float64 (`np.float64`)",
            k.to_str()
        ),
    };
    Ok((values, shape))
}

/// Every value of an array of non-negative integers.
pub(super) fn read_indices(path: &Path, name: &str) -> anyhow::Result<(Vec<u64>, Vec<u64>)> {
    let (o, shape) = open(path, name)?;
    let signed = |v: Vec<i64>| -> anyhow::Result<Vec<u64>> {
        v.into_iter()
            .enumerate()
            .map(|(row, x)| {
                u64::try_from(x).map_err(|_| anyhow::anyhow!("{name} row {row}: {x} is negative"))
            })
            .collect()
    };
    let values = match (o.kind, o.bytes) {
        (TypeChar::Uint, 8) => o.npy.into_vec::<u64>()?,
        (TypeChar::Uint, 4) => widen(o.npy.into_vec::<u32>()?),
        (TypeChar::Uint, 2) => widen(o.npy.into_vec::<u16>()?),
        (TypeChar::Uint, 1) => widen(o.npy.into_vec::<u8>()?),
        (TypeChar::Int, 8) => signed(o.npy.into_vec::<i64>()?)?,
        (TypeChar::Int, 4) => signed(
            o.npy
                .into_vec::<i32>()?
                .into_iter()
                .map(i64::from)
                .collect(),
        )?,
        (TypeChar::Int, 2) => signed(
            o.npy
                .into_vec::<i16>()?
                .into_iter()
                .map(i64::from)
                .collect(),
        )?,
        (TypeChar::Int, 1) => signed(o.npy.into_vec::<i8>()?.into_iter().map(i64::from).collect())?,
        (k, b) => bail!(
            "{name} holds {}{b} values; write integers (`np.int64`)",
            k.to_str()
        ),
    };
    Ok((values, shape))
}

fn widen<T: Into<u64>>(v: Vec<T>) -> Vec<u64> {
    v.into_iter().map(Into::into).collect()
}

/// Every value of an array of flags.
pub(super) fn read_flags(path: &Path, name: &str) -> anyhow::Result<(Vec<bool>, Vec<u64>)> {
    let (o, shape) = open(path, name)?;
    if (o.kind, o.bytes) == (TypeChar::Bool, 1) {
        return Ok((o.npy.into_vec::<bool>()?, shape));
    }
    drop(o);
    let (v, shape) = read_indices(path, name)?;
    let flags = v
        .into_iter()
        .enumerate()
        .map(|(row, x)| match x {
            0 => Ok(false),
            1 => Ok(true),
            x => bail!("{name} row {row}: {x} is not a flag (0 or 1)"),
        })
        .collect::<anyhow::Result<_>>()?;
    Ok((flags, shape))
}
