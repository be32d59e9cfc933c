# Handover Studio planner configuration. Units: metres, degrees where the key says _deg.
default_gripper: parallel_85
grasps:
  facet_angle_tol_deg: 8.0       # coplanar triangles within this angle join one facet
  normal_smoothing_rings: 2      # smooth scan normals over this many rings before clustering
  antipodal_tol_deg: 15.0        # contact normals must be opposite within this angle
  min_overlap_area: 6.0e-5       # m^2; overlap of the two contact patches' projections
  min_pad_area: 3.0e-5          # m^2; pad contact re-measured along the closing axis (a 2 x 15 mm strip)
  min_facet_area: 5.0e-5         # m^2; smaller facets take part in no facet pair
  site_grid_spacing: 0.01        # m; large overlaps (a book cover) get a grid of sites
  rotation_step_deg: 15.0        # hand rotations about the closing axis
  surface_sample_spacing: 0.004  # m; surface samples for ray-cast antipodal sites (curved parts)
  collision_sample_spacing: 0.0025  # m; object surface points for the fast collision pre-test
  max_collision_samples: 8000    # large objects get a wider spacing (ambiguity goes to the exact check)
  contact_tol: 0.003             # m; contacts re-measured along the closing axis
  max_backoff: 0.008             # m; hand may back off along its approach axis to clear the table
  support_clearance: 0.002       # m; gripper kept this far above the support plane
  site_merge_distance: 0.004     # m; nearly identical sites are merged
  rays_on_paired_facets: true   # ray-cast sites also on planar facets (denser sites)
  max_sites: 200
  max_candidates: 4000
  exact_collision_check: true
gc5:
  weights:                       # relative weights of the five terms in the total
    shape: 1.0
    collision: 1.0
    functionality: 1.0
    safety: 1.0
    manners: 1.0
  clearance_scale: 0.02          # m; clearance that earns a full collision score
  part_margin: 0.002             # m; annotated parts inflated by this for contact tests
limits:
  max_faces: 500000
  max_file_bytes: 200000000
