//! Fig. 3: the toy examples (both rows), with [`crate::toy`].

use std::path::Path;

use crate::toy::{TOY_ITERATIONS, TOY_STEPS, ToyResult, ToyRow, run_toy};

use super::SEED;
use crate::csv::{Table, matrix_table};
use crate::plot::{Figure, HeatMap, LinePlot, MODEL, OBSERVED, Panel, Series, format_number};
use crate::report::{Report, labelled_matrix_rows};
use crate::timer::Stages;

/// Panel letters of the two rows (the paper's A-C and D-F).
const LETTERS: [[&str; 3]; 2] = [["A", "B", "C"], ["D", "E", "F"]];

fn panels(res: &ToyResult, letters: &[&str; 3]) -> Vec<Panel> {
    let mut out = Vec::new();
    for (m, letter) in letters.iter().enumerate() {
        let mut series = Vec::new();
        for j in 0..3 {
            let c = 3 * m + j;
            let obs: Vec<f64> = (0..res.data.nrows()).map(|t| res.data[(t, c)]).collect();
            let modelled: Vec<f64> = (0..res.rollout.nrows())
                .map(|t| res.rollout[(t, c)])
                .collect();
            let lab = |s: &str| if j == 0 { s.to_string() } else { String::new() };
            series.push(Series::indexed(lab("observed"), obs, OBSERVED));
            let mut g = Series::indexed(lab("model"), modelled, MODEL);
            g.width = 1;
            series.push(g);
        }
        out.push(Panel::Lines(LinePlot {
            title: format!(
                "{letter}: f = {} cycles / 50 steps, phase {}",
                res.row.frequencies[m], res.row.phases[m]
            ),
            x_label: "time step".into(),
            y_label: "y".into(),
            series,
            vlines: vec![(TOY_STEPS - 1) as f64],
            hlines: Vec::new(),
        }));
    }
    let labels: Vec<String> = letters.iter().map(|s| s.to_string()).collect();
    out.push(Panel::Heat(HeatMap {
        title: "σ²_rr / σ²_mr".into(),
        rows: labels.clone(),
        cols: labels,
        values: res.relative_coupling().concat(),
        x_label: "to part r".into(),
        y_label: "from part m".into(),
    }));
    out
}

/// Runs both rows, writes `fig3_toy.{png,svg}` and the CSVs, returns the report section.
pub fn run(out: &Path, timer: &mut Stages) -> Result<Report, String> {
    let rows = [ToyRow::ALL_DIFFERENT, ToyRow::TWO_SAME];
    let mut results = Vec::new();
    for (k, row) in rows.iter().enumerate() {
        let res = timer.step(
            &format!("fit row {} ({TOY_ITERATIONS} SCG iterations)", row.name),
            || run_toy(row, SEED, TOY_ITERATIONS, &mut ()),
        );
        let res = res.map_err(|e| format!("toy row {}: {e}", row.name))?;
        let labels: Vec<String> = LETTERS[k].iter().map(|s| s.to_string()).collect();
        matrix_table("from\\to", &labels, &res.relative_coupling().concat())
            .write(&out.join(format!("fig3_toy_coupling_{}.csv", row.name)))?;
        let mut names = vec!["t".to_string()];
        let mut cols: Vec<Vec<f64>> = vec![(0..res.rollout.nrows()).map(|t| t as f64).collect()];
        for (m, letter) in LETTERS[k].iter().enumerate() {
            for j in 0..3 {
                names.push(format!("observed_{letter}{j}"));
                cols.push(
                    (0..res.data.nrows())
                        .map(|t| res.data[(t, 3 * m + j)])
                        .collect(),
                );
                names.push(format!("model_{letter}{j}"));
                cols.push(
                    (0..res.rollout.nrows())
                        .map(|t| res.rollout[(t, 3 * m + j)])
                        .collect(),
                );
            }
        }
        let name_refs: Vec<&str> = names.iter().map(String::as_str).collect();
        let col_refs: Vec<&[f64]> = cols.iter().map(Vec::as_slice).collect();
        Table::from_columns(&name_refs, &col_refs)
            .write(&out.join(format!("fig3_toy_series_{}.csv", row.name)))?;
        results.push(res);
    }
    let figure = Figure {
        title: "Fig. 3: toy examples (blue: observed, red: model reproduction and continuation)"
            .into(),
        columns: 4,
        panel_size: (360, 280),
        panels: results
            .iter()
            .zip(&LETTERS)
            .flat_map(|(r, l)| panels(r, l))
            .collect(),
    };
    timer.step("draw fig3_toy", || figure.save(&out.join("fig3_toy")))?;

    let mut rep = Report::new();
    rep.heading(2, "Fig. 3: toy examples");
    rep.paragraph(&format!(
        "Data as in the paper: 50 time steps of three sine waves per part (amplitudes 1, 2, 3, \
         phases 2πj/3 apart), Gaussian noise s.d. 0.1 (seed {SEED}). Model: coupled GPDM, three \
         parts, 2-D latents, order 2, RBF + linear dynamics kernel for every pair, joint MAP fit \
         with SCG, {TOY_ITERATIONS} iterations. Red: mean-prediction roll-out of 100 steps from \
         the first two latent points (steps 0-49 reproduce, 50-99 continue; the vertical line \
         marks the end of the training data). Row 1 (A-C): frequencies 2, 3, 5 cycles per 50 \
         steps; row 2 (D-F): 2, 3, 3 cycles, E and F 1 rad apart."
    ));
    rep.image("Fig. 3", "fig3_toy.png");
    for (k, res) in results.iter().enumerate() {
        let l = &LETTERS[k];
        rep.paragraph(&format!(
            "Row {} ({}-{}): relative coupling σ²_rr/σ²_mr (row m drives column r), \
             `fig3_toy_coupling_{}.csv`; objective {:.1} → {:.1} in {} iterations ({}); \
             reproduction RMSE per part (steps 0-49 vs the noisy data) {}.",
            k + 1,
            l[0],
            l[2],
            res.row.name,
            res.report.initial_value,
            res.report.final_value,
            res.report.optim.iterations,
            res.report.stop_description(),
            res.reproduction_rmse
                .iter()
                .map(|v| format!("{v:.3}"))
                .collect::<Vec<_>>()
                .join(", ")
        ));
        let mut header = vec!["from \\ to".to_string()];
        header.extend(l.iter().map(|s| s.to_string()));
        rep.table(&header, &labelled_matrix_rows(&res.relative_coupling(), l));
    }
    let b = results[1].relative_coupling();
    let a = results[0].relative_coupling();
    let max_off_a = (0..3)
        .flat_map(|m| (0..3).filter(move |&r| r != m).map(move |r| (m, r)))
        .map(|(m, r)| a[m][r])
        .fold(0.0, f64::max);
    rep.bullets(&[
        format!(
            "Paper, left (A-C): \"no strong coupling between the parts (small off-diagonal \
             values)\". Here: largest off-diagonal value {}.",
            format_number(max_off_a)
        ),
        format!(
            "Paper, right (D-F): \"the coupling from part E to parts E and F is strong. Hence, \
             part E can be used to drive both parts E and F.\" Here: E→F = {}, F→E = {}, \
             D→E = {}, D→F = {}, E→D = {}, F→D = {}.",
            format_number(b[1][2]),
            format_number(b[2][1]),
            format_number(b[0][1]),
            format_number(b[0][2]),
            format_number(b[1][0]),
            format_number(b[2][0])
        ),
    ]);
    Ok(rep)
}
