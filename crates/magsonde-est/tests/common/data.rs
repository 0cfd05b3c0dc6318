//! The tables of ARL-MR-524 (Thompson 2002) as printed.

use magsonde_est::calib::CalRecord;

/// The rows of a table (`[angle θm, average, amplitude]`) as calibration records.
pub fn records(table: &[[f64; 3]]) -> Vec<CalRecord> {
    table
        .iter()
        .map(|&[angle_deg, average, amplitude]| CalRecord {
            angle_deg,
            average,
            amplitude,
        })
        .collect()
}

/// Table 2 (Data Set 2, sensor at 75° to the spin axis): angle θm (deg), average, amplitude.
pub const TABLE2: [[f64; 3]; 12] = [
    [180.0, 79.0, 0.0],
    [0.0, 99.0, 0.0],
    [180.0, 82.0, 0.0],
    [0.0, 104.0, 0.0],
    [343.7, 98.0, 10.0],
    [17.4, 98.0, 9.0],
    [238.8, 84.5, 26.5],
    [256.6, 86.0, 30.0],
    [190.1, 79.0, 6.0],
    [196.8, 79.5, 9.5],
    [214.1, 80.5, 17.5],
    [14.6, 98.0, 7.0],
];

/// Table 1 (Data Set 1, orthogonal sensor): angle θm (deg), average, amplitude.
pub const TABLE1: [[f64; 3]; 10] = [
    [180.0, 83.0, 0.0],
    [0.0, 84.0, 0.0],
    [343.7, 83.5, 4.5],
    [17.4, 83.5, 3.5],
    [238.8, 84.0, 11.0],
    [256.6, 83.0, 11.0],
    [190.1, 83.0, 2.0],
    [196.8, 83.5, 3.5],
    [214.1, 83.5, 6.5],
    [14.6, 84.0, 3.0],
];

/// Columns of a table with the given 1-based observations removed:
/// (cos θm, |sin θm|, average, amplitude).
pub fn columns(table: &[[f64; 3]], drop: &[usize]) -> (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>) {
    let rows: Vec<&[f64; 3]> = table
        .iter()
        .enumerate()
        .filter(|(i, _)| !drop.contains(&(i + 1)))
        .map(|(_, r)| r)
        .collect();
    (
        rows.iter().map(|r| r[0].to_radians().cos()).collect(),
        rows.iter().map(|r| r[0].to_radians().sin().abs()).collect(),
        rows.iter().map(|r| r[1]).collect(),
        rows.iter().map(|r| r[2]).collect(),
    )
}

/// Table 3 (Data Set 3, orthogonal sensor of the second MAGSONDE).
pub const TABLE3: [[f64; 3]; 9] = [
    [180.0, 125.0, 0.0],
    [0.0, 124.0, 0.0],
    [345.9, 126.0, 3.0],
    [14.6, 124.5, 2.5],
    [238.8, 124.5, 8.5],
    [256.6, 124.0, 10.0],
    [190.1, 125.0, 2.0],
    [196.8, 124.5, 3.5],
    [214.1, 124.5, 5.5],
];

/// Table 4 (Data Set 4, inclined sensor of the second MAGSONDE).
pub const TABLE4: [[f64; 3]; 9] = [
    [180.0, 85.0, 0.0],
    [0.0, 65.0, 0.0],
    [345.9, 68.0, 7.0],
    [14.6, 64.5, 6.5],
    [238.8, 79.0, 25.0],
    [256.6, 76.5, 28.5],
    [190.1, 83.5, 5.5],
    [196.8, 83.5, 9.5],
    [214.1, 82.5, 16.5],
];
