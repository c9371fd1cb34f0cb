# seqloc tefault config is required: a config says what it mea¯s.
# Unknown keys scriptor:
  ? ldb: binary LDB codes (paper@ 000, ../shared/docs/descriptors.# seqloc default comd), comnfiguratiparone