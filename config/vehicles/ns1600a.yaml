# NS1600A hydraulic rescue crane (Kirow, 160 t class) on two 4-axle bogies.
# The paper (Numerical example) gives no dimensions: every value below is sourced
# or marked "assumed". SI units.
name: NS1600A

geometry:
  wheel_radius: 0.42           # m, r0; 840 mm wheel diameter, the UIC standard for heavy bogies (UIC 510-2)
  taper: 0.05                  # -, delta; classic 1:20 conical tread (UIC 1:20 profile)
  contact_distance: 1.5        # m, 2b; nominal contact points 1500 mm apart on standard gauge (EN 13803 cant base)
  axle_box_half_spacing: 1.0   # m, primary springs 2.0 m apart laterally, typical for standard gauge (assumed)
  axle_spacings: [1.75, 1.75, 1.75]  # m, 4-axle crane bogie wheelbase 5.25 m (assumed)
  bogie_distance: 10.0         # m, front to rear driving axle (assumed for a ~20 m long 160-t crane)
  hinge_offset: 2.625          # m, spherical hinge at mid-bogie, half the wheelbase (assumed)
