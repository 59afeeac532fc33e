#!/bin/bash
R=/tmp/r10p/final
case $1 in
s7) date -u; $R/run_all.sh dev hro_paper ;;
s8) date -u; $R/run_all.sh dev oracle-room_prior ;;
esac
date -u; echo done $1
