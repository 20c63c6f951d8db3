//! Which shard of a sweep this process runs: `--shard I/N`, or a Slurm job array's
//! task (`SLURM_ARRAY_TASK_ID`, `SLURM_ARRAY_TASK_COUNT`, `SLURM_ARRAY_TASK_MIN`).
use super::AppError;

/// Parse `I/N` (1-based `I`, `1 ≤ I ≤ N`).
pub fn parse_shard(text: &str) -> Result<(usize, usize), AppError> {
    let bad = || AppError::Invalid(format!("shard `{text}`: expected I/N with 1 <= I <= N"));
    let (i, n) = text.split_once('/').ok_or_else(bad)?;
    let (i, n): (usize, usize) = (
        i.trim().parse().map_err(|_| bad())?,
        n.trim().parse().map_err(|_| bad())?,
    );
    if i == 0 || n == 0 || i > n {
        return Err(bad());
    }
    Ok((i, n))
}

/// The environment variables [`shard_from_slurm`] reads, in its argument order.
pub const SLURM_SHARD_VARS: [&str; 3] = [
    "SLURM_ARRAY_TASK_ID",
    "SLURM_ARRAY_TASK_COUNT",
    "SLURM_ARRAY_TASK_MIN",
];

/// The shard of a Slurm array task, from the values of [`SLURM_SHARD_VARS`] (`None`
/// for an unset variable): `I = ID − MIN + 1` (`ID + 1` without `MIN`, for an array
/// `--array=0-(N−1)`) of `N = COUNT`. `Ok(None)` when neither `ID` nor `COUNT` is set
/// (not an array job). An unparsable value, only one of `ID` and `COUNT`, or an `I`
/// outside `1..=N` (an array with a step or gaps) is an error naming the variable.
pub fn shard_from_slurm(
    id: Option<&str>,
    count: Option<&str>,
    min: Option<&str>,
) -> Result<Option<(usize, usize)>, AppError> {
    let [v_id, v_count, v_min] = SLURM_SHARD_VARS;
    let num = |var: &str, v: &str| -> Result<usize, AppError> {
        v.trim().parse::<usize>().map_err(|_| {
            AppError::Invalid(format!(
                "{var}=`{v}`: expected a whole number >= 0 (for `sweep --shard`)"
            ))
        })
    };
    let (id, count) = match (id, count) {
        (None, None) => return Ok(None),
        (Some(_), None) => {
            return Err(AppError::Invalid(format!(
                "{v_id} is set but {v_count} is not: cannot tell the shard (give --shard I/N)"
            )))
        }
        (None, Some(_)) => {
            return Err(AppError::Invalid(format!(
                "{v_count} is set but {v_id} is not: cannot tell the shard (give --shard I/N)"
            )))
        }
        (Some(i), Some(n)) => (num(v_id, i)?, num(v_count, n)?),
    };
    if count == 0 {
        return Err(AppError::Invalid(format!("{v_count}=0: no tasks")));
    }
    let min = min.map(|m| num(v_min, m)).transpose()?.unwrap_or(0);
    if id < min {
        return Err(AppError::Invalid(format!(
            "{v_id}={id} is below {v_min}={min}"
        )));
    }
    let i = id - min + 1;
    if i > count {
        return Err(AppError::Invalid(format!(
            "{v_id}={id} gives shard {i} of {v_count}={count} (min {min}): \
             use a contiguous array such as --array=0-{}",
            count - 1
        )));
    }
    Ok(Some((i, count)))
}

/// [`shard_from_slurm`] on this process's environment.
pub fn shard_from_env() -> Result<Option<(usize, usize)>, AppError> {
    let [id, count, min] = SLURM_SHARD_VARS.map(|v| std::env::var(v).ok());
    shard_from_slurm(id.as_deref(), count.as_deref(), min.as_deref())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slurm_array_tasks_map_to_shards() {
        // --array=0-7: task 0 is shard 1/8, task 7 is shard 8/8.
        assert_eq!(
            shard_from_slurm(Some("0"), Some("8"), None).unwrap(),
            Some((1, 8))
        );
        assert_eq!(
            shard_from_slurm(Some("7"), Some("8"), None).unwrap(),
            Some((8, 8))
        );
        // --array=1-8 sets MIN = 1: task 1 is shard 1/8.
        assert_eq!(
            shard_from_slurm(Some("1"), Some("8"), Some("1")).unwrap(),
            Some((1, 8))
        );
        assert_eq!(
            shard_from_slurm(Some("12"), Some("4"), Some("9")).unwrap(),
            Some((4, 4))
        );
        assert_eq!(shard_from_slurm(None, None, Some("3")).unwrap(), None);
    }

    #[test]
    fn bad_slurm_values_name_the_variable() {
        let err = |id, count, min| shard_from_slurm(id, count, min).unwrap_err().to_string();
        assert!(err(Some("x"), Some("4"), None).starts_with("SLURM_ARRAY_TASK_ID=`x`"));
        assert!(err(Some("1"), Some("-4"), None).starts_with("SLURM_ARRAY_TASK_COUNT=`-4`"));
        assert!(err(Some("1"), Some("4"), Some("")).starts_with("SLURM_ARRAY_TASK_MIN=``"));
        assert!(err(Some("1"), None, None).contains("SLURM_ARRAY_TASK_COUNT is not"));
        assert!(err(None, Some("4"), None).contains("SLURM_ARRAY_TASK_ID is not"));
        assert!(err(Some("1"), Some("0"), None).contains("SLURM_ARRAY_TASK_COUNT=0"));
        // --array=0-6:2 (4 tasks): task 6 would be shard 7 of 4.
        assert!(err(Some("6"), Some("4"), None).contains("shard 7 of SLURM_ARRAY_TASK_COUNT=4"));
        assert!(err(Some("2"), Some("4"), Some("3")).contains("below SLURM_ARRAY_TASK_MIN=3"));
    }
}
