//! Where segmentation breaks as the SNR falls (docs/segmentation.md): blobs 64³ (porosity 0.35)
//! and a sphere pack, synthetic CT with blur σ 0.8, each denoiser with Otsu.
//! Run: `cargo run --release --example segment_snr`.
use rockvox::generate::synthetic_ct::{synthetic_ct, CtParams};
use rockvox::generate::GeneratorSpec;
use rockvox::io::{Metadata, SampleType, Volume, VoxelSize};
use rockvox::segment::{score, segment, Denoise, Method, SegmentParams};

fn main() {
    let media = [
        ("blobs φ 0.35 (blobiness 0.5)", GeneratorSpec::Blobs { size: [64, 64, 64], porosity: 0.35, blobiness: 0.5, periodic: false, seed: 3 }),
        ("pack φ 0.65", GeneratorSpec::RandomPack { size: [64, 64, 64], porosity: 0.65, diameters: rockvox::generate::random_pack::Diameters::Uniform { min: 10.0, max: 18.0 }, periodic: true, seed: 5, max_attempts: 20_000, supersample: None }),
    ];
    println!("| medium | SNR | denoiser | porosity error | pore Dice | accuracy | time (s) |\n|---|---|---|---|---|---|---|");
    for (name, spec) in media {
        let (t, _) = spec.generate(VoxelSize::default()).unwrap();
        for snr in [20.0, 10.0, 5.0, 3.0, 2.0, 1.5, 1.0] {
            let p = CtParams { snr, blur_sigma: 0.8, seed: 11, output: SampleType::U16, ..Default::default() };
            let g = Volume::new(synthetic_ct(t.label_data().unwrap(), &p).unwrap(), Metadata::default());
            for (dn, d) in [("none", vec![]), ("median r1", vec![Denoise::Median(1)]), ("median r2", vec![Denoise::Median(2)]), ("gaussian σ1", vec![Denoise::Gaussian(1.0)]), ("diffusion 10", vec![Denoise::Diffusion { iterations: 10, kappa: None }])] {
                let tm = std::time::Instant::now();
                let (s, _) = segment(&g, &SegmentParams { denoise: d, method: Method::Otsu, ..Default::default() }).unwrap();
                let secs = tm.elapsed().as_secs_f64();
                let sc = score(&s, &t).unwrap();
                let dice = sc.dice.iter().find(|x| x.0 == 0).unwrap().1;
                println!("| {name} | {snr} | {dn} | {:+.4} | {dice:.4} | {:.4} | {secs:.2} |", sc.porosity_error, sc.accuracy);
            }
        }
    }
}
