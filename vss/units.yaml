# The one unit the mufric nodes use, in vss-tools' unit file format.
percent:
  definition: Percent
  unit: percent
  quantity: relation
  allowed-datatypes: ['numeric']
