"""Save a matplotlib figure as PNG atomically (shared by the plotting scripts)."""

import matplotlib.pyplot as plt

from stereomatch import io

#: zlib level of the PNGs: 6 (PIL's default) takes ~3x as long for files ~10 % smaller.
COMPRESS_LEVEL = 3


def save_figure(fig, path, dpi=110):
    """Write ``fig`` to ``path`` as a PNG at ``dpi``, cropped to its drawn content (0.1 in pad).

    The crop box is measured from the artists' extents at the output dpi, as
    ``bbox_inches="tight"`` measures it, but without that option's extra pass over the whole
    figure (which resamples every image once more only to throw the pixels away).
    """
    fig.set_dpi(dpi)
    bbox = fig.get_tightbbox(fig.canvas.get_renderer()).padded(0.1)
    with io.atomic_write(path) as fh:
        fig.savefig(fh, format="png", dpi=dpi, bbox_inches=bbox, pil_kwargs={"compress_level": COMPRESS_LEVEL})
    plt.close(fig)
