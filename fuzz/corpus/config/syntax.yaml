{{[[: -
  - !!binary x
&a *a