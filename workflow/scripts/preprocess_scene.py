"""RGB to gray, resize, double: a scene folder to a compressed .npz bundle."""

from job import run

from stereomatch import io, preprocess


def main():
    bundle = preprocess.preprocess_folder(
        snakemake.input.scene,
        snakemake.params.ndisp,
        snakemake.params.scale,
        disparity_range=snakemake.params.disparity_range,
    )
    io.write_preprocessed(snakemake.output.pair, **bundle)


run(snakemake, main)
