map:
  ? [correspondence_radius_m]
  : 25
