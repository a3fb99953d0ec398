"""PNG figures: the world, the path, and the convergence curve (matplotlib, Agg backend)."""

import numpy as np

from ..core.collision.terrain import TerrainField


def pyplot():
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def draw_world(ax, planner, max_points=4000):
    """Draw terrain surfaces and the occupied grid points of other obstacles on a 3D axis."""
    spec = planner.spec
    for field in planner.collision.terrains:
        _draw_terrain(ax, field, spec)
    occupied = ~planner.point_free
    if planner.collision.terrains:
        # points under a terrain are already shown by its surface
        pts = planner.grid.all_points()
        under = np.zeros(planner.grid.shape, dtype=bool)
        for field in planner.collision.terrains:
            under |= pts[..., 2] < field.surface_height(pts[..., 0], pts[..., 1])
        occupied &= ~under
    pts = planner.grid.all_points()[occupied]
    if len(pts) > max_points:
        pts = pts[np.random.default_rng(0).choice(len(pts), max_points, replace=False)]
    if len(pts):
        ax.scatter(pts[:, 0], pts[:, 1], pts[:, 2], s=4, c='0.45', alpha=0.35, depthshade=False)
    ax.set_xlim(spec.bounds_min[0], spec.bounds_max[0])
    ax.set_ylim(spec.bounds_min[1], spec.bounds_max[1])
    ax.set_zlim(spec.bounds_min[2], spec.bounds_max[2])
    ax.set_xlabel('x [m]')
    ax.set_ylabel('y [m]')
    ax.set_zlabel('z [m]')


def _draw_terrain(ax, field: TerrainField, spec):
    xs = field.origin[0] + field.spacing * np.arange(field.shape[0])
    ys = field.origin[1] + field.spacing * np.arange(field.shape[1])
    keep_x = (xs >= spec.bounds_min[0] - 1e-9) & (xs <= spec.bounds_max[0] + 1e-9)
    keep_y = (ys >= spec.bounds_min[1] - 1e-9) & (ys <= spec.bounds_max[1] + 1e-9)
    gx, gy = np.meshgrid(xs[keep_x], ys[keep_y], indexing='ij')
    h = np.maximum(field.surface[np.ix_(keep_x, keep_y)], spec.bounds_min[2])
    ax.plot_surface(gx, gy, h, cmap='terrain', alpha=0.55, linewidth=0, antialiased=True,
                    rstride=1, cstride=1)


def draw_path(ax, path, color='crimson', label=None):
    """Draw a path (N, 3) with start and goal markers."""
    if len(path) == 0:
        return
    ax.plot(path[:, 0], path[:, 1], path[:, 2], '-o', color=color, ms=2.5, lw=2, label=label)
    ax.scatter(*path[0], c='green', s=40, depthshade=False)
    ax.scatter(*path[-1], c='blue', s=40, depthshade=False)


def plot_result(planner, result, filename):
    """Write a PNG with the world and path (left) and the convergence curve (right)."""
    plt = pyplot()
    fig = plt.figure(figsize=(12, 5.2))
    ax = fig.add_subplot(1, 2, 1, projection='3d')
    draw_world(ax, planner)
    draw_path(ax, result.path, label=f'{result.variant}: {result.length:.2f} m')
    ax.set_title(f'{result.variant} ACO, seed {result.seed}: {result.status.value}')
    if result.ok:
        ax.legend(loc='upper left')
    draw_convergence(fig.add_subplot(1, 2, 2), result.history_best, result.history_mean,
                     result.optimum)
    fig.tight_layout()
    fig.savefig(filename, dpi=110)
    plt.close(fig)


def draw_convergence(ax, best, mean=None, optimum=None, label='best so far'):
    """Draw best-so-far (and mean) length against iteration, with the layered optimum."""
    best = np.array(best, dtype=float)
    it = np.arange(1, len(best) + 1)
    if len(it):
        # a few iterations (a colony that met its optimum at once): points, not only a line
        ax.plot(it, np.where(np.isfinite(best), best, np.nan), label=label,
                marker='o' if len(it) <= 30 else None)
        if mean is not None:
            ax.plot(it, np.array(mean, dtype=float), alpha=0.6, label='iteration mean')
    if optimum is not None:
        ax.axhline(float(optimum), color='k', ls='--', lw=1,
                   label=f'layered optimum {float(optimum):.2f} m')
    ax.set_xlabel('iteration (NC)')
    ax.set_ylabel('path length [m]')
    ax.set_title('convergence')
    ax.grid(alpha=0.3)
    ax.legend()
