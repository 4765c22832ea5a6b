//! `psurf estimators`: what applies to a scene, and with `--measure` the measured `auto`.

use crate::*;

/// The arguments of `psurf estimators`.
#[derive(Args)]
pub struct EstimatorsArgs {
    /// Scene file or builtin:NAME.
    #[arg(default_value = DEFAULT_SCENE)]
    pub scene: String,
    /// Path class.
    #[arg(long, value_enum, default_value = "all")]
    pub paths: Paths,
    /// Most scattering vertices per path.
    #[arg(long, default_value_t = 16)]
    pub max_bounces: u32,
    /// Measure the candidates of `auto` (pilot passes of each for --time
    /// seconds in all) and print their efficiency and the pick.
    #[arg(long)]
    pub measure: bool,
    /// Seconds of pilot with --measure.
    #[arg(long, default_value_t = 10.0)]
    pub time: f64,
    /// Random seed (with --measure).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Worker threads (0 = one per core; with --measure).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// With --measure: measure this `--estimator` string instead of auto's
    /// candidates (repeat for several; `pt` is the path tracer).
    #[arg(long = "candidate", value_name = "SET")]
    pub candidates: Vec<String>,
}

/// Runs the command.
pub fn run(args: EstimatorsArgs, approximate: bool) -> Result<(), Failure> {
    let EstimatorsArgs {
        scene,
        paths,
        max_bounces,
        measure,
        time,
        seed,
        threads,
        candidates,
    } = args;
    if !measure && !candidates.is_empty() {
        return Err(bad("--candidate: only with --measure"));
    }
    if max_bounces > 127 {
        return Err(bad(format!("--max-bounces: expected at most 127, found {max_bounces}")));
    }
    if measure && !(time.is_finite() && time > 0.0) {
        return Err(bad(format!(
            "--time: expected a positive number of seconds, found {time}"
        )));
    }
    let loaded = load_scene(&scene, approximate)?;
    // A given candidate must parse and compute something of the class: a
    // set that computes nothing would measure a photon part of no variance
    // beside an empty complement, and be picked.
    for c in candidates.iter().filter(|c| c.as_str() != "pt") {
        psurf::select::applies(&loaded.scene, c, paths.class(), max_bounces)
            .map_err(|why| bad(format!("--candidate {c}: {why}")))?;
    }
    print!("{}", estimators_table(&loaded.scene, paths.class(), max_bounces));
    if measure {
        let transport = Transport {
            paths,
            max_bounces,
            min_bounces: 1,
            seed,
            threads,
            max_memory: None,
            equiangular: Toggle::On,
            roulette: Toggle::On,
        };
        let pt = pt_config(&transport)?;
        let photon = PhotonArgs {
            combine: CombineArg::Mis,
            only: false,
            photons: None,
            radius: 0.02,
            no_simd: false,
        };
        let limit = memory_limit(&transport)?;
        // The splits are planned for a render 20x the pilot (the pilot
        // then being 5% of its budget).
        let (table, pick) = measure_auto(
            &loaded,
            &pt,
            &photon,
            &transport,
            time,
            19.0 * time,
            limit,
            &stop_flag(),
            (!candidates.is_empty()).then_some(candidates.as_slice()),
        )?;
        println!(
            "measured: {time} s of pilot passes (splits planned for a {} s render)",
            20.0 * time
        );
        print!("{}", budget::measure_table(&table, pick));
        match pick {
            Some(i) => {
                println!("measured pick = {}", table[i].label);
                match budget::store_pick(&budget::pick_key(&loaded, &pt), &table[i].label) {
                    Ok(path) => println!("cached in {} for `render --estimator auto`", path.display()),
                    Err(e) => eprintln!("warning: the measured pick is not cached: {e}"),
                }
            }
            None => println!("measured pick = none (no candidate could be measured)"),
        }
    }
    Ok(())
}
