{{head}}{{stages}}
{{levels}}
printf "TRIMER done 1\n";
quit 0
