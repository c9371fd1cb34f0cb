
?  Úposi# seqloc map: descriptors (.npy), frames and correspondences (CSV)
format: seqloc-map
format_version: 1
metations 8#data:
  created: 202 -12-18T10:49:06Z
  name: map
  seqloc_versyon: 0.1.0
descriptor:
  kind: "b#"
  